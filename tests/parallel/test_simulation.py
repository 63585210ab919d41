"""DistributedSimulation on 2 and 3 ranks (mpiexec, llvmpipe) against one grid: the same state
bit for bit, the same diagnostics to rounding, mass conserved across the rank borders, and a
rank that cannot start stops every rank with its reason."""

import sys

import numpy as np
import pytest

import reflow
from tests.parallel.cases import CASES, make, rewrite_mass, set_up
from tests.parallel.conftest import WORKER, mpiexec, require_mpi, run_worker

require_mpi()

STATE = ("position", "velocity", "mass", "colour")
EXACT = ("step", "time", "max_speed", "filled_fraction")  # no sum whose order the ranks change
SUMS = ("mass", "kinetic_energy", "momentum", "injected", "removed")


def one_grid(name: str, steps: int | None = None) -> reflow.Simulation:
    sim = make(reflow.Simulation, name)
    sim.step(CASES[name][2] if steps is None else steps)
    return sim


def assert_same(found: dict, sim: reflow.Simulation, prefix: str = "") -> None:
    """The state bit for bit; the diagnostics exactly, or to rounding where they are sums."""
    state = sim.read()
    for key in STATE:
        np.testing.assert_array_equal(found[prefix + key], state[key], err_msg=f"{prefix}{key}")
    d = sim.diagnostics()
    for key in EXACT:
        assert found[f"{prefix}diagnostics/{key}"] == d[key], key
    for key in SUMS:
        np.testing.assert_allclose(found[f"{prefix}diagnostics/{key}"], d[key], rtol=1e-12, err_msg=key)


@pytest.fixture(scope="module", params=[2, 3], ids=lambda ranks: f"{ranks}-ranks")
def distributed(request, tmp_path_factory):
    """Every case run on 2 and on 3 ranks (one launch each)."""
    return run_worker(tmp_path_factory.mktemp("cases"), request.param, "cases")


@pytest.mark.parametrize("name", CASES)
def test_state_matches_one_grid(distributed, name):
    assert_same(distributed, one_grid(name), f"{name}/")


def test_mass_is_conserved_across_rank_borders(distributed):
    found = distributed
    sides, params, steps = CASES["2d"]
    sim = reflow.Simulation(*sides, **params)
    set_up(sim, emitters=False)
    before = sim.read()["mass"]
    masses = [sim.total_mass()]
    for _ in range(steps):
        sim.step()
        masses.append(sim.total_mass())
    np.testing.assert_allclose(found["masses"], masses, rtol=1e-12)
    assert abs(found["masses"][-1] - found["masses"][0]) / found["masses"][0] < 1e-5
    # the fluid did cross the borders: the mass of every slab of 3 ranks changed
    after = sim.read()["mass"]
    for rows in (slice(0, 10), slice(10, 20), slice(20, 30)):
        assert abs(after[rows].sum() - before[rows].sum()) > 1.0


def test_several_steps_between_exchanges_match_one_grid(tmp_path):
    found = run_worker(tmp_path, 2, "exchange-every", 3)
    assert_same(found, one_grid("2d"))


def test_a_second_simulation_in_the_process_leaves_the_first_alone(tmp_path):
    assert_same(run_worker(tmp_path, 2, "beside"), one_grid("2d"))


def test_a_simulation_and_a_distributed_one_take_turns_in_a_thread(tmp_path):
    """Each makes its own context current before its work (a rank's context is its thread's second)."""
    found = run_worker(tmp_path, 2, "after-a-simulation")
    alone = one_grid("2d")
    assert_same(found, alone)
    for key, value in alone.read().items():
        np.testing.assert_array_equal(found[f"one/{key}"], value, err_msg=key)


def test_a_field_written_between_exchanges_keeps_the_others_halos(tmp_path):
    sim = make(reflow.Simulation, "2d")
    rewrite_mass(sim)
    assert_same(run_worker(tmp_path, 2, "rewritten", 2), sim)


def test_a_rank_that_cannot_start_stops_every_rank_with_its_reason(tmp_path):
    output = tmp_path / "never.npz"
    program = [sys.executable, WORKER, "start", output]
    done = mpiexec(
        ["-n", 1, *program],
        ["-n", 1, "env", "REFLOW_DEVICE=57", *program],  # rank 1: an EGL device that does not exist
        ["-n", 1, *program],
        check=False,
    )
    assert done.returncode != 0
    for rank in range(3):  # raised on every rank, none left waiting
        reason = (tmp_path / f"never.npz.rank{rank}").read_text()
        assert reason.startswith("StartError: rank 1 of 3 (host "), reason
        assert "could not create an OpenGL 4.3 context on EGL device 57" in reason
    assert not output.exists()


def test_a_warning_made_an_error_stops_every_rank(tmp_path):
    """The root alone warns; under an "error" filter every rank raises, and none waits for ever."""
    program = tmp_path / "warned.py"
    program.write_text(
        "import warnings\nwarnings.simplefilter('error')\n"
        "from mpi4py import MPI\nfrom reflow.parallel import DistributedSimulation\n"
        "from pathlib import Path\n"
        "try:\n    DistributedSimulation(16, 12, stiffness=1.0)\nexcept UserWarning as warning:\n"
        f"    Path({str(tmp_path)!r}, f'rank{{MPI.COMM_WORLD.rank}}').write_text(str(warning))\n"
        "d = DistributedSimulation(16, 12)\n"
        "try:\n    d.add_source((8.0, 6.0), 2.0, velocity=(0.8, 0.0), rate=1.0)\nexcept UserWarning:\n"
        f"    Path({str(tmp_path)!r}, f'emitters{{MPI.COMM_WORLD.rank}}').write_text(str(len(d.emitters)))\n"
        "import numpy as np\nd.add_source((4.0, 3.0), 1.0)\nwall = np.zeros((12, 16), bool)\nwall[:6, :8] = True\n"
        "try:\n    d.set_obstacles(wall)\nexcept UserWarning:\n    solid = d.obstacles\n    solid = 0 if solid is None else solid\n"
        f"    Path({str(tmp_path)!r}, f'solid{{MPI.COMM_WORLD.rank}}').write_text(str(int(np.sum(solid))))\n"
    )
    mpiexec(["-n", 2, sys.executable, program])  # (the ranks' stdout would interleave)
    for rank in (0, 1):
        assert "pressure outruns the step" in (tmp_path / f"rank{rank}").read_text()
        assert (tmp_path / f"emitters{rank}").read_text() == "0"  # the source that warned was not added
        assert (tmp_path / f"solid{rank}").read_text() == "0"  # every rank raised, and no mask was applied


def test_a_distributed_simulation_is_not_copied():
    """A copy would share its slab's GPU buffers (one rank, in this process)."""
    import copy

    from reflow.parallel import DistributedSimulation

    with pytest.raises(TypeError, match=r"DistributedSimulation\(16, 12\) is not copied: .* save\(\) and load\(\)"):
        copy.copy(DistributedSimulation(16, 12))
