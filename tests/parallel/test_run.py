"""``mpiexec -n K reflow run``: the outputs of one grid's run, and its checkpoints resume on other K."""

import subprocess
import sys

import numpy as np

from reflow.cli import main
from reflow.io.diagnostics import DiagnosticsLog
from tests.parallel.conftest import TIMEOUT, environment, mpiexec, require_mpi

require_mpi()

SCENE = """
[grid]
width = 40
height = 30
[run]
steps = 60
[[sources]]
position = [8, 15]
radius = 3
velocity = [0.4, 0.0]
colour = [0.1, 0.9, 0.2]
[[sinks]]
position = [34, 15]
size = [6, 6]
[[obstacles]]
position = [20, 15]
size = [4, 10]
[output.diagnostics]
file = "OUT/run.csv"
every = 20
[[output.frames]]
format = "npz"
folder = "OUT/npz"
every = 30
[output.checkpoints]
folder = "OUT/ckpt"
every = 30
"""


def reflow_run(ranks: int, *arguments):
    mpiexec(["-n", ranks, sys.executable, "-m", "reflow", "run", *arguments, "--quiet"])


def test_run_under_mpi_writes_what_one_grid_writes(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for name in ("one", "two", "three"):
        (tmp_path / f"{name}.toml").write_text(SCENE.replace("OUT", name))
    assert main(["run", "one.toml", "--quiet"]) == 0
    reflow_run(2, "two.toml")
    assert sorted(p.name for p in (tmp_path / "two/ckpt").iterdir()) == [
        "checkpoint_0000000030",
        "checkpoint_0000000060",
    ]
    # resumed half-way on 3 ranks
    reflow_run(3, "three.toml", "--resume", "two/ckpt/checkpoint_0000000030")
    # and without mpiexec (its own process: a distributed run makes its own GL context): one rank of any K
    (tmp_path / "four.toml").write_text(SCENE.replace("OUT", "four"))
    resume = [sys.executable, "-m", "reflow", "run", "four.toml", "--resume", "two/ckpt/checkpoint_0000000030"]
    subprocess.run([*resume, "--quiet"], check=True, env=environment(), timeout=TIMEOUT)

    # the frame of step 60 is the second in every run: the resumed one continues the numbering
    assert sorted(p.name for p in (tmp_path / "three/npz").iterdir()) == ["frame_00001.npz"]
    names = ("one", "two", "three", "four")
    final = {name: dict(np.load(tmp_path / name / "npz/frame_00001.npz")) for name in names}
    assert final["one"]["step"] == 60
    for name in names[1:]:
        for key, value in final["one"].items():
            np.testing.assert_array_equal(final[name][key], value, err_msg=f"{name}: {key}")
    one, two = (DiagnosticsLog.read(tmp_path / name / "run.csv") for name in ("one", "two"))
    np.testing.assert_array_equal(two["step"], one["step"])
    np.testing.assert_allclose(two["mass"], one["mass"], rtol=1e-12)


def test_an_output_that_cannot_be_written_stops_every_rank_before_the_run(tmp_path, monkeypatch):
    """Only the root writes; an output it could not write is refused by every rank before the run
    (none waits in a collective call), and the error is said once."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SCENE.replace('folder = "OUT/npz"', 'folder = "/proc/reflow-frames"'))
    done = mpiexec(["-n", 2, sys.executable, "-m", "reflow", "run", "s.toml", "--quiet"], check=False)
    assert done.returncode == 2
    message = "output.frames[0].folder = '/proc/reflow-frames' is not allowed: '/proc' cannot be written"
    assert done.stderr.count(message) == 1, done.stderr
