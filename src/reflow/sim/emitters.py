"""Sources and sinks: what the user asked for, and the table the emit pass reads.

The emit pass (shaders/emit.glsl) runs one dispatch per emitter over the work-group tiles
of its bounding box; every tile owns one double-precision ledger slot that sums the mass
its cells gained or lost, so injected and removed mass are exact.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from . import reference
from .checks import fail, in_range, vector
from .params import FLOAT32_TINY

KINDS = ("source", "sink")

#: The local size of every pass of the grid (include/grid.glsl's WORKGROUP_*), x first, by dimension.
WORKGROUP = {2: (128, 2), 3: (32, 4, 4)}
ROUND, SQUARE = {2: "circle", 3: "sphere"}, {2: "rectangle", 3: "box"}  # the shapes' names, for errors
CIRCLE, RECTANGLE = 0, 1
TABLE_DTYPE = np.dtype(
    [
        ("centre", "<f4", 4),
        ("extent", "<f4", 4),
        ("motion", "<f4", 4),
        ("colour", "<f4", 4),
        ("tiles", "<i4", 4),
        ("across", "<i4", 4),
    ]
)


@dataclass(frozen=True)
class Emitter:
    """A source or a sink, as returned by ``Simulation.add_source`` / ``Simulation.add_sink``.
    Vectors have the grid's dimension: ``(x, y)`` or ``(x, y, z)``."""

    kind: str  # "source" or "sink"
    position: tuple[float, ...]  # centre of the shape
    radius: float | None  # a circle (a sphere in 3D) ...
    size: tuple[float, ...] | None  # ... or a rectangle (a box): its sides
    velocity: tuple[float, ...]
    colour: tuple[float, float, float]
    rate: float | None  # mass per step, spread evenly over the emitter's fluid cells
    density: float | None  # sources only: fill every cell up to this mass

    @staticmethod
    def make(kind, position, radius, size, velocity=None, colour=(0.0, 0.0, 0.0), rate=None, density=None, dims=None):
        """A validated emitter in ``dims`` dimensions (default: the length of ``position``)."""
        if kind not in KINDS:
            raise fail("kind", kind, f"choose from {', '.join(KINDS)}")
        if dims is None:
            dims = len(position) if isinstance(position, (tuple, list, np.ndarray)) else 2
        position = vector("position", position, dims, -1e6, 1e6)
        if (radius is None) == (size is None):
            sides = "(w, h)" if dims == 2 else "(w, h, d)"
            raise fail(
                "radius", radius, f"give exactly one of radius (a {ROUND[dims]}) or size={sides} (a {SQUARE[dims]})"
            )
        if radius is not None:
            radius = in_range("radius", radius, 0.0, 1e6, low_open=True)
        else:
            size = vector("size", size, dims, 0.0, 1e6)
            if min(size) <= 0:
                raise fail("size", size, "every side must be > 0")
        velocity = vector("velocity", (0.0,) * dims if velocity is None else velocity, dims, -1e6, 1e6)
        colour = vector("colour", colour, 3, 0.0, 1.0)
        if rate is not None:
            rate = in_range("rate", rate, FLOAT32_TINY, 1e9)
        if density is not None:
            density = in_range("density", density, FLOAT32_TINY, 1e6)  # less: 0 or a denormal in float32
        if kind == "source" and rate is not None and density is not None:
            raise fail("rate", rate, "give either rate (mass per step) or density (fill to this mass), not both")
        if kind == "source" and rate is None and density is None:
            raise ValueError(
                "rate and density are missing: a source takes rate (mass per step) or density (fill to this mass)"
            )
        if kind == "sink":  # it takes mass and gives none: no fill, and no velocity or colour for it
            for name, value in (("density", density), ("velocity", velocity), ("colour", colour)):
                if value is not None and any(np.atleast_1d(value)):
                    raise fail(name, value, "a sink has none (it takes a rate, or none to empty its cells)")
        return Emitter(kind, position, radius, size, velocity, colour, rate, density)

    @staticmethod
    def source(position, radius, size, velocity, colour, rate, density, params) -> Emitter:
        """The source of ``Simulation.add_source``: ``rate`` or ``density``, not both; with neither, it fills
        to ``params.rest_mass``."""
        if rate is None and density is None:
            density = params.rest_mass
        return Emitter.make("source", position, radius, size, velocity, colour, rate, density, params.dim)

    def too_fast(self, params) -> str | None:
        """A warning if the source's velocity is beyond what the step lets its fluid keep, or None."""
        if max(map(abs, self.velocity)) <= params.max_speed:
            return None
        return (
            f"velocity = {list(self.velocity)} is beyond max_speed = {params.max_speed:g}: the step clamps each "
            "component of the source's fluid to it"
        )

    @property
    def dims(self) -> int:
        return len(self.position)

    @property
    def extent(self) -> tuple[float, ...]:
        """Half-sizes of the shape."""
        if self.radius is not None:
            return (self.radius,) * self.dims
        return tuple(side / 2.0 for side in self.size)

    def covers(self, shape, first_row: int = 0) -> np.ndarray:
        """Boolean mask of the grid of ``shape`` (``[y, x]`` or ``[z, y, x]``): the cells whose centre
        lies in the shape (in float32, as the shader). ``first_row``: the mask's rows along the slowest
        axis are a slab of a larger grid from this row on (reflow.parallel)."""
        starts = (first_row,) + (0,) * (len(shape) - 1)
        axes = np.meshgrid(
            *(np.arange(s, s + n, dtype=np.float32) + np.float32(0.5) for s, n in zip(starts, shape)), indexing="ij"
        )
        rel = [axis - np.float32(c) for axis, c in zip(axes[::-1], self.position)]  # x first
        if self.radius is not None:
            squared = rel[0] * rel[0]
            for r in rel[1:]:
                squared = squared + r * r
            return squared <= np.float32(self.radius) * np.float32(self.radius)
        inside = np.ones(tuple(shape), bool)
        for r, e in zip(rel, self.extent):
            inside &= np.abs(r) <= np.float32(e)
        return inside

    def bounding_box(self, shape) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """(first, end) cells, x first, that may be covered, clipped to the grid."""
        sides = tuple(reversed(shape))
        first = tuple(max(0, math.floor(c - e) - 1) for c, e in zip(self.position, self.extent))
        end = tuple(min(n, math.ceil(c + e) + 1) for c, e, n in zip(self.position, self.extent, sides))
        return first, end

    def tiles(self, shape) -> tuple[tuple[int, ...], int]:
        """(work-group tiles along each axis, tiles in all) of the bounding box."""
        first, end = self.bounding_box(shape)
        across = tuple(max(1, -(-(b - a) // t)) for a, b, t in zip(first, end, WORKGROUP[self.dims]))
        return across, math.prod(across)

    def pass_kind(self, cells: int) -> tuple[int, float]:
        """(kind, amount) as the emit pass reads them, for an emitter over ``cells`` fluid cells."""
        if self.kind == "source":
            if self.rate is not None:
                return reference.SOURCE_RATE, self.rate / max(cells, 1)
            return reference.SOURCE_FILL, self.density
        if self.rate is not None:
            return reference.SINK_RATE, self.rate / max(cells, 1)
        return reference.SINK_DRAIN, 0.0


@dataclass(frozen=True)
class Paint(Emitter):
    """The fluid of ``Simulation.paint``: a source that fills once, and whose mass joins the motion
    of the fluid there (velocities mixed by mass) rather than setting it, as a source's nozzle does."""

    @staticmethod
    def of(source: Emitter) -> Paint:
        return Paint(**{f.name: getattr(source, f.name) for f in dataclasses.fields(Emitter)})

    def pass_kind(self, cells: int) -> tuple[int, float]:
        return reference.PAINT_FILL, self.density


def ledger_slots(emitters: list[Emitter], shape) -> list[tuple[int, int]]:
    """(first ledger slot, tiles) of every emitter."""
    slots, first = [], 0
    for e in emitters:
        count = e.tiles(shape)[1]
        slots.append((first, count))
        first += count
    return slots


def _padded(values, fill=0.0) -> tuple:
    """A 2D or 3D vector as the table's three components."""
    return (*values, *(fill,) * (3 - len(values)))


def table(emitters: list[Emitter], solid: np.ndarray) -> np.ndarray:
    """The emit pass's table, one row an emitter."""
    shape = solid.shape
    rows = np.zeros(len(emitters), TABLE_DTYPE)
    for row, e, (slot, _) in zip(rows, emitters, ledger_slots(emitters, shape)):
        kind, amount = e.pass_kind(int((e.covers(shape) & ~solid).sum()))
        first, _ = e.bounding_box(shape)
        across, _ = e.tiles(shape)
        row["centre"] = (*_padded(e.position), CIRCLE if e.radius is not None else RECTANGLE)
        row["extent"] = (*_padded(e.extent), amount)
        row["motion"] = (*_padded(e.velocity), kind)
        row["colour"] = (*e.colour, 0.0)
        row["tiles"] = (*_padded(first, 0), slot)
        row["across"] = (*_padded(across, 1), 0)
    return rows


def fluid_cells_under(emitter: Emitter, solid: np.ndarray) -> int:
    """The fluid cells that ``emitter`` covers on a grid whose obstacles are ``solid``."""
    return int((emitter.covers(solid.shape) & ~solid).sum())


def covered_fluid_cells(emitter: Emitter, solid: np.ndarray, what: str | None = None) -> int:
    """:func:`fluid_cells_under`; a ValueError, naming the emitter as ``what`` (default: its kind),
    where it covers none."""
    cells = fluid_cells_under(emitter, solid)
    if cells == 0:
        where = "obstacles fill all its cells" if emitter.covers(solid.shape).any() else "it covers no cell"
        raise fail(
            "position",
            tuple(round(c, 6) for c in emitter.position),
            f"the {what or emitter.kind} covers no fluid cell of the {' x '.join(map(str, solid.shape[::-1]))} "
            f"grid: {where}",
        )
    return cells


def uncovered_warnings(emitters, fluid_cells: list[int]) -> list[str]:
    """A warning for each emitter whose cells (``fluid_cells`` of them are fluid) obstacles now fill."""
    return [
        f"the {e.kind} at {e.position} now covers no fluid cell: it moves no mass until the obstacles leave it some"
        for e, cells in zip(emitters, fluid_cells)
        if cells == 0
    ]
