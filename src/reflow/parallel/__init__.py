"""One grid on several GPUs through MPI: slabs along the slowest axis, one a rank, with halos
exchanged between neighbours (docs/parallel.md). Needs mpi4py and an MPI: ``pip install reflow[mpi]``."""

from .simulation import DistributedSimulation, StartError, agree

__all__ = ["DistributedSimulation", "StartError", "agree"]
