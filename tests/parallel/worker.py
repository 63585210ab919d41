"""Run under mpiexec by the tests: ``worker.py COMMAND OUTPUT [ARGS]``. The root writes what the
tests compare to OUTPUT (.npz)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from mpi4py import MPI

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository, for tests.parallel.cases

from reflow.parallel import DistributedSimulation
from reflow.parallel.simulation import StartError
from tests.parallel.cases import CASES, make, rewrite_mass, set_up


def results(sim, prefix: str) -> dict[str, np.ndarray]:
    """The state and diagnostics, gathered on the root (None elsewhere)."""
    state, d = sim.read(), sim.diagnostics()
    if state is None:
        return {}
    scalars = {key: np.asarray(value) for key, value in d.items()}
    return {
        **{prefix + key: value for key, value in state.items()},
        **{f"{prefix}diagnostics/{key}": value for key, value in scalars.items()},
    }


def cases(output, names=None):
    """Every case (or those named): the state after its steps, and the mass after every step of
    the first case without emitters."""
    found = {}
    for name in names.split(",") if names else CASES:
        sim = make(DistributedSimulation, name)
        sim.step(CASES[name][2])
        found.update(results(sim, f"{name}/"))
        sim.release()
    sides, params, steps = CASES["2d"]
    sim = DistributedSimulation(*sides, **params)
    set_up(sim, emitters=False)
    masses = [sim.total_mass()]
    for _ in range(steps):
        sim.step()
        masses.append(sim.total_mass())
    found["masses"] = np.array(masses)
    return found


def exchange_every(output, steps_per_exchange):
    sim = make(DistributedSimulation, "2d", steps_per_exchange=int(steps_per_exchange))
    sim.step(CASES["2d"][2])
    return results(sim, "")


def beside(output):
    """The "2d" case stepped while another distributed simulation lives in the same process."""
    sim = make(DistributedSimulation, "2d")
    other = DistributedSimulation(20, 30)
    sim.step(CASES["2d"][2])
    found = results(sim, "")
    other.release()
    return found


def after_a_simulation(output):
    """The "2d" case on a Simulation made first and on a DistributedSimulation made after it (whose
    rank's context is the thread's second), stepped in turns."""
    import reflow

    sim = make(reflow.Simulation, "2d")
    distributed = make(DistributedSimulation, "2d")
    for _ in range(CASES["2d"][2]):
        sim.step()
        distributed.step()
    return {**results(distributed, ""), **{f"one/{key}": value for key, value in sim.read().items()}}


def rewritten(output, steps_per_exchange):
    """The "2d" case, its mass written anew between two halo exchanges (see rewrite_mass)."""
    sim = make(DistributedSimulation, "2d", steps_per_exchange=int(steps_per_exchange))
    rewrite_mass(sim)
    return results(sim, "")


def save(output, folder, steps):
    sim = make(DistributedSimulation, "2d")
    sim.step(int(steps))
    sim.save(folder)
    return results(sim, "")


def resume(output, folder, steps):
    sim = DistributedSimulation.load(folder)
    sim.step(int(steps))
    return results(sim, "")


def start(output):
    """Start, or write why not to ``OUTPUT.rankN`` (the ranks' stderr interleave) and raise."""
    try:
        DistributedSimulation(16, 24)
    except StartError as error:
        Path(f"{output}.rank{MPI.COMM_WORLD.rank}").write_text(f"{type(error).__name__}: {error}")
        raise
    return {}


COMMANDS = {
    "cases": cases,
    "exchange-every": exchange_every,
    "beside": beside,
    "after-a-simulation": after_a_simulation,
    "rewritten": rewritten,
    "save": save,
    "resume": resume,
    "start": start,
}

if __name__ == "__main__":
    command, output, *arguments = sys.argv[1:]
    found = COMMANDS[command](output, *arguments)
    if MPI.COMM_WORLD.rank == 0:
        np.savez(output, **found)
