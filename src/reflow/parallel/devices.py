"""Which EGL device each rank draws on, and whether this process was launched by MPI."""

from __future__ import annotations

import os
import threading

import moderngl

from ..gpu.context import GLUnavailableError, chosen_devices, create_context, is_software

#: Variables that the MPI launchers reflow knows set to the number of ranks: MPICH (Hydra's PMI),
#: Open MPI, and PMIx-based launchers.
RANK_COUNT_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "PMIX_SIZE")
RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK")


def _launcher_number(names: tuple[str, ...], default: int) -> int:
    for name in names:
        value = os.environ.get(name, "").strip()
        if value.isdigit():
            return int(value)
    return default


def launched_ranks() -> int:
    """How many ranks the MPI launcher started (1 when not launched by one), read from the
    environment so that mpi4py is imported only when MPI is in use."""
    return _launcher_number(RANK_COUNT_VARIABLES, 1)


def launched_rank() -> int:
    """This process's rank as the MPI launcher numbered it (0 when not launched by one)."""
    return _launcher_number(RANK_VARIABLES, 0)


#: The context of this process's rank, made once a thread: every DistributedSimulation of the
#: thread draws on it, as every Simulation draws on reflow.gpu.get_context()'s.
_contexts = threading.local()


def rank_context(local_rank: int):
    """The context of the rank ``local_rank`` of its host, made on first use: ``REFLOW_DEVICE`` as
    a comma-separated list gives local rank i the device ``list[i % len(list)]`` (one index: every
    rank); unset, local rank i takes EGL device i if that is a GPU, else the device reflow picks by
    itself (so a software renderer is shared by all the ranks of a host)."""
    if getattr(_contexts, "pid", None) != os.getpid():  # a thread's own, and a forked process's own
        _contexts.pid, _contexts.by_rank = os.getpid(), {}
    made = _contexts.by_rank.get(local_rank)
    if made is None or isinstance(made.mglo, moderngl.InvalidObject):  # none yet, or released
        _contexts.by_rank[local_rank] = _new_context(local_rank)
    return _contexts.by_rank[local_rank]


def _new_context(local_rank: int):
    devices = chosen_devices()
    if devices:
        return create_context(devices[local_rank % len(devices)])
    try:
        ctx = create_context(local_rank)
    except GLUnavailableError:  # fewer EGL devices than ranks on this host
        return create_context()
    if is_software(ctx.info["GL_RENDERER"]):
        ctx.release()  # a GPU may be there under another index
        return create_context()
    return ctx
