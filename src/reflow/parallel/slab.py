"""One rank's part of a distributed grid: an ordinary :class:`~reflow.sim.Simulation` over its
owned rows and halo rows, whose passes are the whole grid's, told by two uniforms
(``shaders/include/slab.glsl``) where it lies in the whole grid and which rows it owns."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..gpu import read_buffer
from ..sim import Simulation, storage
from ..sim.emitters import Emitter, table
from .decomposition import SlabBounds


class Slab(Simulation):
    """The local grid of a rank: ``sides`` of the whole grid (x first), rows cut to ``bounds``.

    Emitters are kept twice: shifted into local coordinates (so that the bounding boxes and
    ledger tiles are the local grid's) and as given, in whole-grid coordinates, for the table
    the emit pass reads, with the per-cell amount of the whole grid's fluid cells."""

    def __init__(self, sides: tuple[int, ...], bounds: SlabBounds, params, ctx):
        self.bounds = bounds  # before the base class uploads the uniforms
        self._whole_sides = sides
        self._whole_emitters: list[Emitter] = []
        self._whole_fluid_cells: list[int] = []
        self._halo_staging = None  # the read-back buffer of the halo exchange, grown once
        local = (*sides[:-1], bounds.local_rows)
        super().__init__(local[0], local[1], local[2] if len(local) == 3 else None, params, ctx=ctx)

    def _called(self) -> str:
        return f"DistributedSimulation({', '.join(map(str, self._whole_sides))})"

    def uniform_values(self) -> dict[str, object]:
        return {
            **super().uniform_values(),
            "slab_origin": self.bounds.local_first,
            "halo_rows": (self.bounds.below, self.bounds.above),
        }

    # --- emitters -----------------------------------------------------------------

    def _local(self, emitter: Emitter) -> Emitter:
        position = (*emitter.position[:-1], emitter.position[-1] - self.bounds.local_first)
        return dataclasses.replace(emitter, position=position)

    def set_fluid_cells(self, counts: list[int]) -> None:
        """The whole grid's fluid cells under each emitter, which the per-cell rates divide by."""
        self._require_live()
        self._whole_fluid_cells = list(counts)
        self._upload_emitters()

    def add_emitter(self, emitter: Emitter, fluid_cells: int) -> None:
        """Add ``emitter`` (whole-grid coordinates), which covers ``fluid_cells`` of the whole grid,
        even where it covers none of this slab's."""
        self._whole_emitters.append(emitter)
        self._whole_fluid_cells.append(fluid_cells)
        self._append_emitter(self._local(emitter))

    def remove_emitter_at(self, index: int) -> None:
        self._whole_emitters.pop(index)
        self._whole_fluid_cells.pop(index)
        self.remove_emitter(self._emitters[index])

    def _upload_emitters(self):
        rows = table(self._emitters, self._solid)
        for row, emitter, cells in zip(rows, self._whole_emitters, self._whole_fluid_cells):
            row["centre"][: self.dimensions] = emitter.position
            row["extent"][3] = emitter.pass_kind(cells)[1]
        if self._emitter_buffer is not None:
            self._emitter_buffer.release()
        self._emitter_buffer = self.ctx.buffer(rows.tobytes())

    def emitter_totals(self) -> np.ndarray:
        """The mass each emitter added (< 0: removed) in the owned cells, from the ledger."""
        ledger = self._read_ledger()
        return np.array([ledger[first : first + count].sum() for first, count in self._emitter_slots], np.float64)

    def restore_records(self, totals, retired: dict[str, float], removed_by_obstacles: float) -> None:
        """Put a checkpoint's ledger totals (one an emitter), retired totals and mass removed by
        obstacles into this slab's records."""
        self._require_live()
        if self._emitters:
            ledger = np.zeros(sum(count for _, count in self._emitter_slots), np.float64)
            for (first, _), total in zip(self._emitter_slots, totals):
                ledger[first] = total
            self._ledger.write(ledger.tobytes())
        self._retired = dict(retired)
        self._removed_by_obstacles = removed_by_obstacles

    # --- state --------------------------------------------------------------------

    def set_obstacles(self, mask) -> None:
        """As the base class, counting only the owned cells' fluid as removed."""
        mass = self._read_raw()[1][..., 0][self.bounds.owned]
        removed = float(mass[np.asarray(mask, bool)[self.bounds.owned]].astype(np.float64).sum())
        before = self._removed_by_obstacles
        super().set_obstacles(mask)
        self._removed_by_obstacles = before + removed

    def _warn(self, message: str, stacklevel: int) -> None:
        """Not said: the DistributedSimulation says its warnings on the root, once for the whole grid (the
        speed of sound, a source too fast, an emitter that obstacles cover, which a slab's own cells may not tell)."""

    def restore(self, motion: np.ndarray, matter: np.ndarray, solid: np.ndarray) -> None:
        """Raw state and obstacles of a checkpoint, as they were (see Simulation.from_snapshot)."""
        self._require_live()
        self._solid = solid.astype(bool)
        if self._params.storage == "fp32":
            self._solid_buffer.write(self._solid.astype(np.uint32).tobytes())
        self._write_raw(motion, matter)

    def _buffers(self):
        return (*super()._buffers(), self._halo_staging)

    # --- halo exchange ------------------------------------------------------------

    def exchange_halos(self, comm, below: int, above: int) -> None:
        """Copy the owned border rows of the state into the neighbours' halos and theirs into this
        slab's: ranks ``below`` and ``above`` (MPI.PROC_NULL at the grid's border)."""
        self._require_live()
        p, b = self._params, self.bounds
        row_cells = self.cells // self.bounds.local_rows
        motion_bytes = storage.motion_bytes(p.storage, self.dimensions)
        matter_bytes = storage.state_bytes(p.storage, self.dimensions) - motion_bytes
        owned_end = b.below + (b.end - b.first)
        largest_send = max(b.below, b.above, 1) * row_cells * max(motion_bytes, matter_bytes)
        if self._halo_staging is None or self._halo_staging.size < largest_send:
            if self._halo_staging is not None:
                self._halo_staging.release()
            self._halo_staging = self.ctx.buffer(reserve=largest_send)
        for buffer, cell_bytes in (
            (self._motion[self._motion_now], motion_bytes),
            (self._matter[self._matter_now], matter_bytes),
        ):
            if cell_bytes == 0:  # the packed 2D storage keeps a cell in its motion buffer alone
                continue
            row = row_cells * cell_bytes
            # upwards: the top owned rows to the halo under the rank above, and ours from below
            self._swap(comm, buffer, (owned_end - b.above) * row, b.above * row, above, 0, b.below * row, below)
            # downwards: the bottom owned rows to the halo over the rank below, and ours from above
            self._swap(comm, buffer, b.below * row, b.below * row, below, owned_end * row, b.above * row, above)

    def _swap(
        self, comm, buffer, send_at: int, send_bytes: int, dest: int, receive_at: int, receive_bytes: int, source
    ):
        """Send ``send_bytes`` of ``buffer`` from ``send_at`` to rank ``dest`` while receiving
        ``receive_bytes`` from rank ``source`` into it at ``receive_at`` (no bytes: no neighbour)."""
        sent = read_buffer(self.ctx, buffer, send_bytes, send_at, self._halo_staging)
        received = bytearray(receive_bytes)
        comm.Sendrecv(sent, dest=dest, recvbuf=received, source=source)
        if receive_bytes:
            buffer.write(bytes(received), receive_at)
