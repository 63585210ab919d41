"""Running tests/parallel/worker.py under mpiexec, with the MPI that reflow[mpi] installs."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest


def _mpi_missing() -> str | None:
    """Why MPI cannot be imported, or None; asked of a child process, so that this one does not
    start MPI itself."""
    done = subprocess.run([sys.executable, "-c", "from mpi4py import MPI"], check=False, capture_output=True, text=True)
    return None if done.returncode == 0 else done.stderr.strip().splitlines()[-1]


_missing = _mpi_missing()


def require_mpi() -> None:
    """Skip the calling test module, with the reason, where MPI cannot be imported."""
    if _missing is not None:
        pytest.skip(f"MPI cannot be imported ({_missing}): pip install 'reflow[mpi]'", allow_module_level=True)


WORKER = Path(__file__).with_name("worker.py")
SOURCE = Path(__file__).resolve().parents[2] / "src"
TIMEOUT = 180  # seconds: a hung collective fails the test rather than the whole run


def mpiexec_path() -> str:
    beside = Path(sys.executable).with_name("mpiexec")  # the mpich wheel's, in the environment's bin
    found = str(beside) if beside.exists() else shutil.which("mpiexec")
    if found is None:
        pytest.skip("mpi4py is installed but no mpiexec is found beside the Python or on PATH")
    return found


def environment() -> dict[str, str]:
    """This process's environment, with reflow's source first on the path (a checkout need not be installed)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SOURCE), *filter(None, [env.get("PYTHONPATH")])])
    return env


def mpiexec(*blocks: list[str], check: bool = True) -> subprocess.CompletedProcess:
    """``mpiexec`` of one or more ``[-n, K, program, args...]`` blocks (joined by ':')."""
    command = [mpiexec_path()]
    for i, block in enumerate(blocks):
        command += ([":"] if i else []) + [str(part) for part in block]
    done = subprocess.run(command, check=False, capture_output=True, text=True, timeout=TIMEOUT, env=environment())
    if check and done.returncode != 0:
        raise AssertionError(f"{' '.join(command)} exited {done.returncode}:\n{done.stdout}\n{done.stderr}")
    return done


def run_worker(tmp_path: Path, ranks: int, command: str, *arguments) -> dict[str, np.ndarray]:
    """What the worker's root wrote after ``command`` on ``ranks`` ranks."""
    output = tmp_path / f"{command}-{ranks}.npz"
    mpiexec(["-n", ranks, sys.executable, WORKER, command, output, *arguments])
    with np.load(output) as data:
        return {key: data[key] for key in data.files}
