"""One grid on several GPUs through MPI: slabs along the slowest axis, one a rank, with halos
exchanged between neighbours (docs/parallel.md). Needs mpi4py and an MPI: ``pip install reflow[mpi]``.

mpi4py is imported (and MPI initialised) only when a name below is first used, so that a
one-GPU run, which reads :mod:`reflow.parallel.devices`, neither needs it nor starts MPI."""

__all__ = ["DistributedSimulation", "StartError", "agree"]


def __getattr__(name: str):
    if name in __all__:
        from . import simulation

        return getattr(simulation, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
