"""The simulation of one grid split between MPI ranks, one GPU a rank.

Every method is collective: all the ranks of the communicator call it, in the same order.
Arrays going in are taken from the root rank (the others may pass None) and scattered;
arrays coming out are gathered on the root (the others get None). Emitters and parameters
must be given alike on every rank, as a scene file gives them.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
from mpi4py import MPI

from ..sim import Params, checks
from ..sim.checks import array, fail, grid_sides, integer
from ..sim.clock import Clocked
from ..sim.emitters import Emitter, covered_fluid_cells, fluid_cells_under, uncovered_warnings
from ..sim.params import stability_warning
from ..sim.reference import cell_centres
from ..sim.simulation import MAX_SPEED, NotCopied, diagnostics_of, grid_arguments, make_params
from ..sim.state import checked_fields, state_fields
from .decomposition import halo_rows, split
from .devices import rank_context
from .slab import Slab

ROOT = 0


class StartError(RuntimeError):
    """A rank could not start (no OpenGL context, a grid its device cannot hold, ...); raised on
    every rank, naming the rank and the reason."""


def agree(comm: MPI.Comm, action):
    """``action()`` on every rank; where it raised on any rank, the error of the first such rank
    is raised on every rank, so that none goes on alone into a collective call that the others
    never make (and waits for ever)."""
    try:
        result, error = action(), None
    except Exception as caught:  # noqa: BLE001 - every error must reach the other ranks
        result, error = None, caught
    errors = comm.allgather(_portable(error))
    failed = next((rank for rank, e in enumerate(errors) if e is not None), None)
    if failed is None:
        return result
    if failed == comm.rank:
        raise error
    raise errors[failed]


def _portable(error: Exception | None) -> Exception | None:
    """``error``, or a RuntimeError with its text where it cannot travel to the other ranks."""
    if error is None:
        return None
    try:
        pickle.loads(pickle.dumps(error))
    except Exception:  # noqa: BLE001 - whatever stops it from being pickled
        return RuntimeError(f"{type(error).__name__}: {error}")
    return error


class DistributedSimulation(Clocked, NotCopied):
    """A :class:`~reflow.sim.Simulation` of a ``width`` x ``height`` (x ``depth``) grid whose rows
    along the slowest axis (y in 2D, z in 3D) are split into slabs, one an MPI rank of ``comm``
    (default: ``MPI.COMM_WORLD``). Its owned cells step exactly as the whole grid's would: see
    docs/parallel.md. ``steps_per_exchange`` steps run between halo exchanges, with a halo of
    ``3 x stencil_radius x steps_per_exchange`` rows."""

    def __init__(
        self,
        width: int,
        height: int,
        depth: int | None = None,
        params: Params | None = None,
        *,
        comm: MPI.Comm | None = None,
        steps_per_exchange: int = 1,
        **kwargs,
    ):
        depth, params = grid_arguments(depth, params)
        if comm is not None and not isinstance(comm, MPI.Comm):
            raise TypeError(f"comm = {comm!r} is not allowed: expected an mpi4py communicator, or None for COMM_WORLD")
        self.comm = MPI.COMM_WORLD if comm is None else comm
        self.rank, self.ranks = self.comm.rank, self.comm.size
        self.grid_size = grid_sides(width, height, depth)
        self.dimensions = len(self.grid_size)
        self.width, self.height = self.grid_size[:2]
        self.depth = None if depth is None else self.grid_size[2]
        self.shape = self.grid_size[::-1]
        self.cells = int(np.prod(self.grid_size))
        self._params = make_params(params, kwargs, self.dimensions)
        self._warn(stability_warning(self._params))
        self.steps_per_exchange = integer("steps_per_exchange", steps_per_exchange, 1, 1000)
        self.halo = halo_rows(self._params.stencil_radius, self.steps_per_exchange)
        self.slabs = split(self.grid_size[-1], self.ranks, self.halo)
        self.bounds = self.slabs[self.rank]
        self._below = self.rank - 1 if self.rank > 0 else MPI.PROC_NULL
        self._above = self.rank + 1 if self.rank < self.ranks - 1 else MPI.PROC_NULL
        host = self.comm.Split_type(MPI.COMM_TYPE_SHARED)
        local_rank = host.rank
        host.Free()

        def start() -> Slab:
            try:
                return Slab(self.grid_size, self.bounds, self._params, rank_context(local_rank))
            except Exception as error:
                raise StartError(
                    f"rank {self.rank} of {self.ranks} (host {MPI.Get_processor_name()}, local rank {local_rank}) "
                    f"could not start: {error}"
                ) from error

        self._slab = agree(self.comm, start)
        self.ctx = self._slab.ctx
        self._emitters: list[Emitter] = []
        # the write checks need the whole mask, which the root alone keeps
        self._root_obstacles = np.zeros(self.shape, bool) if self.rank == ROOT else None
        self._steps_since_exchange = 0
        self.scene = None  # the Scene it was built from, if any: kept in checkpoints

    def _warn(self, message: str | None, below: int = 0) -> None:
        """Warn of ``message`` (the same on every rank, or None) once, on the root, in the caller's
        caller (``below`` frames further out); agreed, so that a warning made an error stops every
        rank, not the root alone."""
        if message:
            warn = lambda: warnings.warn(message, stacklevel=5 + below)
            agree(self.comm, warn if self.rank == ROOT else (lambda: None))

    @property
    def params(self) -> Params:
        return self._params

    def _called(self) -> str:
        return f"DistributedSimulation({', '.join(map(str, self.grid_size))})"

    # --- moving data between the ranks -----------------------------------------------

    def _scatter(self, whole: np.ndarray | None):
        """Each rank's rows (owned and halo) of the root's array ``whole`` (None stays None)."""
        pieces = None
        if self.rank == ROOT:
            pieces = [None if whole is None else whole[s.local_first : s.local_end] for s in self.slabs]
        return self.comm.scatter(pieces, root=ROOT)

    def _gather(self, owned: np.ndarray) -> np.ndarray | None:
        """The whole array on the root, of every rank's owned rows."""
        pieces = self.comm.gather(owned, root=ROOT)
        return None if pieces is None else np.concatenate(pieces)

    def _on_root(self, check) -> None:
        """Run the validation ``check`` on the root and raise its error on every rank."""
        agree(self.comm, check if self.rank == ROOT else lambda: None)

    def _sum(self, values) -> np.ndarray:
        local = np.ascontiguousarray(values, np.float64)
        total = np.empty_like(local)
        self.comm.Allreduce(local, total, op=MPI.SUM)
        return total

    def _refresh_halos(self) -> None:
        self._slab.exchange_halos(self.comm, self._below, self._above)
        self._steps_since_exchange = 0

    def _require_live(self) -> None:
        """Refuse, before anything changes, a released simulation or another thread's call."""
        self._slab._require_live()

    # --- the step -----------------------------------------------------------------

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps, exchanging halos every ``steps_per_exchange`` steps."""
        self._require_live()
        n = left = self._checked_steps(n)
        while left:
            chunk = min(left, self.steps_per_exchange - self._steps_since_exchange)
            self._slab.step(chunk)
            self._steps_since_exchange += chunk
            left -= chunk
            if self._steps_since_exchange == self.steps_per_exchange:
                self._refresh_halos()
        self._advance(n)

    # --- state in and out ---------------------------------------------------------

    def _owned_raw(self) -> tuple[np.ndarray, np.ndarray]:
        motion, matter = self._slab._read_raw()
        return motion[self.bounds.owned], matter[self.bounds.owned]

    def read(self) -> dict[str, np.ndarray] | None:
        """The whole grid's state on the root, as :meth:`Simulation.read` gives it; None elsewhere."""
        motion, matter = self._owned_raw()
        centres = cell_centres(motion.shape[:-1])
        centres[..., -1] += self.bounds.first  # integers and halves: exact
        owned = state_fields(motion, matter, centres)
        pieces = self.comm.gather(owned, root=ROOT)
        if pieces is None:
            return None
        return {key: np.concatenate([piece[key] for piece in pieces]) for key in owned}

    def write(self, *, mass=None, velocity=None, colour=None, position=None) -> None:
        """Replace any subset of the fields, given as whole-grid arrays on the root (see
        :meth:`Simulation.write`); every rank writes its rows, halo included."""
        self._require_live()
        fields = {"mass": mass, "velocity": velocity, "colour": colour, "position": position}
        self._on_root(lambda: checked_fields(self._root_obstacles, self.params, **fields))
        local = {}
        for name in ("mass", "velocity", "colour", "position"):
            piece = self._scatter(self._whole(fields[name]) if self.rank == ROOT else None)
            if piece is not None and name == "position":
                piece = piece.copy()
                piece[..., -1] -= self.bounds.local_first  # exact: the row's own coordinate minus an integer
            local[name] = piece
        if self._steps_since_exchange:  # the fields not written keep their halo rows: bring them up to date
            self._refresh_halos()
        self._slab.write(**local)

    @staticmethod
    def _whole(value):
        return None if value is None else np.asarray(value, np.float64)

    def set_obstacles(self, mask) -> None:
        """Mark solid cells from the root's boolean array of the whole grid's shape (see
        :meth:`Simulation.set_obstacles`)."""
        self._require_live()

        self._on_root(lambda: checks.mask("mask", mask, self.shape, indexed=checks.index_name(self.dimensions)))
        whole = np.asarray(mask).astype(bool) if self.rank == ROOT else None  # checked above
        counts = self._fluid_cells(self._emitters, whole)
        for message in uncovered_warnings(self._emitters, counts):  # before: a warning made an error changes nothing
            self._warn(message)
        if self._steps_since_exchange:
            self._refresh_halos()
        self._slab.set_obstacles(self._scatter(whole))
        if self.rank == ROOT:
            self._root_obstacles = whole
        if self._emitters:
            self._slab.set_fluid_cells(counts)

    @property
    def obstacles(self) -> np.ndarray | None:
        """The whole obstacle mask on the root; None elsewhere."""
        return self._gather(self._slab._solid[self.bounds.owned])

    def set_force_field(self, field) -> None:
        """An acceleration field of the whole grid from the root (see :meth:`Simulation.set_force_field`), or None."""
        self._require_live()
        shape = self.shape + (self.dimensions,)
        indexed = checks.index_name(self.dimensions)
        self._on_root(lambda: None if field is None else array("force_field", field, shape, -1e6, 1e6, indexed=indexed))
        none = self.comm.bcast(field is None if self.rank == ROOT else None, root=ROOT)
        self._slab.set_force_field(None if none else self._scatter(np.asarray(field) if self.rank == ROOT else None))

    # --- sources and sinks --------------------------------------------------------

    def _fluid_cells(self, emitters, solid: np.ndarray | None = None) -> list[int]:
        """The whole grid's fluid cells that each emitter covers, counted on the root's mask (or
        ``solid``, the root's new one), the same on every rank."""
        counted = None
        if self.rank == ROOT:
            counted = [fluid_cells_under(e, self._root_obstacles if solid is None else solid) for e in emitters]
        return self.comm.bcast(counted, root=ROOT)

    def add_source(
        self, position, radius=None, *, size=None, velocity=None, colour=(1.0, 1.0, 1.0), rate=None, density=None
    ) -> Emitter:
        """As :meth:`Simulation.add_source`, in whole-grid coordinates; the same on every rank."""
        emitter = Emitter.source(position, radius, size, velocity, colour, rate, density, self._params)
        return self._add_emitter(emitter, emitter.too_fast(self._params))

    def add_sink(self, position, radius=None, *, size=None, rate=None) -> Emitter:
        """As :meth:`Simulation.add_sink`, in whole-grid coordinates; the same on every rank."""
        return self._add_emitter(Emitter.make("sink", position, radius, size, rate=rate, dims=self.dimensions))

    def _add_emitter(self, emitter: Emitter, warning: str | None = None) -> Emitter:
        """Add ``emitter``, having warned of ``warning``: a warning made an error adds nothing."""
        self._require_live()
        cells = agree(self.comm, lambda: covered_fluid_cells(emitter, self._root_obstacles) if self.rank == ROOT else 0)
        cells = self.comm.bcast(cells, root=ROOT)
        self._warn(warning, below=1)
        self._emitters.append(emitter)
        self._slab.add_emitter(emitter, cells)
        return emitter

    @property
    def emitters(self) -> tuple[Emitter, ...]:
        return tuple(self._emitters)

    def remove_emitter(self, emitter: Emitter) -> None:
        """Stop a source or sink; what it added or removed stays counted."""
        self._require_live()
        index = next((i for i, e in enumerate(self._emitters) if e is emitter), None)
        if index is None:
            raise fail("emitter", emitter, "not an emitter of this simulation")
        self._emitters.pop(index)
        self._slab.remove_emitter_at(index)

    # --- diagnostics --------------------------------------------------------------

    def injected_mass(self) -> float:
        return float(self._sum([self._slab.injected_mass()])[0])

    def removed_mass(self) -> float:
        return float(self._sum([self._slab.removed_mass()])[0])

    def diagnostics(self) -> dict[str, float]:
        """As :meth:`Simulation.diagnostics`: each rank reduces its owned cells on its GPU, then MPI
        adds the sums (and takes the largest speed)."""
        moments = self._slab.moments()
        ledgers = [self._slab.injected_mass(), self._slab.removed_mass()]
        sums = self._sum(np.concatenate([moments, ledgers]))
        sums[MAX_SPEED] = self.comm.allreduce(float(moments[MAX_SPEED]), op=MPI.MAX)
        return diagnostics_of(self, sums[:-2], sums[-2], sums[-1])

    def total_mass(self) -> float:
        return self.diagnostics()["mass"]

    def kinetic_energy(self) -> float:
        return self.diagnostics()["kinetic_energy"]

    def momentum(self) -> tuple[float, ...]:
        return self.diagnostics()["momentum"]

    # --- restart ------------------------------------------------------------------

    def save(self, path) -> None:
        """Write a checkpoint folder: each rank its slab, the root the manifest; see
        :mod:`reflow.parallel.checkpoint`."""
        from .checkpoint import save

        save(self, path)

    @classmethod
    def load(cls, path, *, comm: MPI.Comm | None = None, steps_per_exchange: int = 1) -> DistributedSimulation:
        """The simulation of a checkpoint folder, on however many ranks ``comm`` has."""
        from .checkpoint import load

        return load(path, comm=comm, steps_per_exchange=steps_per_exchange)

    def release(self) -> None:
        self._slab.release()

    def __repr__(self) -> str:
        sides = ", ".join(map(str, self.grid_size))
        return f"DistributedSimulation({sides}, rank {self.rank} of {self.ranks}, step={self.step_count})"
