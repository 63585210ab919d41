"""Splitting a grid into slabs along its slowest axis (y in 2D, z in 3D), one a rank.

A rank holds its owned rows plus ``halo`` rows copied from each neighbour. A step reads at
most ``3 R`` cells away through its stages (density R, forces the density of neighbours 2R,
the gather of moved neighbours 3R), so the halo's outer edge, which the local grid takes for a
wall, disturbs only the ``3 R - 1`` rows next to it in a step: with ``3 R`` rows per step
between exchanges, the owned rows compute exactly what the whole grid would.
"""

from __future__ import annotations

from dataclasses import dataclass


def halo_rows(stencil_radius: int, steps_per_exchange: int) -> int:
    """Rows of halo on each interior side for ``steps_per_exchange`` steps between exchanges: a
    step's reach with the "kernel" estimator (reflow.sim.simulation.step_halo), which covers the
    "cell" estimator's shorter one."""
    return 3 * stencil_radius * steps_per_exchange


@dataclass(frozen=True)
class SlabBounds:
    """One rank's part of the grid, in rows of the slowest axis of the whole grid."""

    first: int  # the first owned row
    end: int  # one past the last owned row
    below: int  # halo rows under the owned ones (0 at the grid's bottom: a wall there)
    above: int  # halo rows over them (0 at the top)

    @property
    def local_first(self) -> int:
        """The whole grid's row at the local grid's row 0."""
        return self.first - self.below

    @property
    def local_end(self) -> int:
        return self.end + self.above

    @property
    def local_rows(self) -> int:
        return self.local_end - self.local_first

    @property
    def owned(self) -> slice:
        """The owned rows, as a slice of the local grid's rows."""
        return slice(self.below, self.below + self.end - self.first)


def split(rows: int, ranks: int, halo: int) -> list[SlabBounds]:
    """The slabs of ``rows`` rows among ``ranks`` ranks, as even as can be (the first ones take
    the remainder). Each must own at least ``halo`` rows, since a halo is copied from the
    neighbour's owned rows alone."""
    if ranks < 1:
        raise ValueError(f"ranks = {ranks} is not allowed: expected at least 1")
    sizes = [rows // ranks + (rank < rows % ranks) for rank in range(ranks)]
    if ranks > 1 and min(sizes) < halo:
        most = max(1, rows // halo)
        raise ValueError(
            f"ranks = {ranks} is not allowed for a grid of {rows} rows along its slowest axis: each rank must own "
            f"at least the halo of {halo} rows (3 x stencil_radius x steps_per_exchange), so at most "
            f"{most} rank{'s' if most > 1 else ''}"
        )
    slabs, first = [], 0
    for rank, size in enumerate(sizes):
        below = halo if rank > 0 else 0
        above = halo if rank < ranks - 1 else 0
        slabs.append(SlabBounds(first, first + size, below, above))
        first += size
    return slabs
