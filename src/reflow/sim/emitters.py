"""Sources and sinks: what the user asked for, and the table the emit pass reads.

The emit pass (shaders/emit.glsl) runs one dispatch per emitter over the 16x16 tiles
of its bounding box; every tile owns one double-precision ledger slot that sums the
mass its cells gained or lost, so injected and removed mass are exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import reference
from .validate import fail, in_range, vector

TILE = 16  # the emit pass's work-group side (include/grid.glsl)
CIRCLE, RECTANGLE = 0, 1
TABLE_DTYPE = np.dtype([("shape", "<f4", 4), ("motion", "<f4", 4), ("colour", "<f4", 4), ("tiles", "<i4", 4)])


@dataclass(frozen=True)
class Emitter:
    """A source or a sink, as returned by ``Simulation.add_source`` / ``Simulation.add_sink``."""

    kind: str  # "source" or "sink"
    position: tuple[float, float]  # centre of the shape
    radius: float | None  # a circle ...
    size: tuple[float, float] | None  # ... or a rectangle (width, height)
    velocity: tuple[float, float]
    colour: tuple[float, float, float]
    rate: float | None  # mass per step, spread evenly over the emitter's fluid cells
    density: float | None  # sources only: fill every cell up to this mass

    @staticmethod
    def make(kind, position, radius, size, velocity=(0.0, 0.0), colour=(0.0, 0.0, 0.0), rate=None, density=None):
        """A validated emitter."""
        position = vector("position", position, 2, -1e6, 1e6)
        if (radius is None) == (size is None):
            raise fail("radius", radius, "give exactly one of radius (a circle) or size=(w, h) (a rectangle)")
        if radius is not None:
            radius = in_range("radius", radius, 0.0, 1e6, low_open=True)
        else:
            size = vector("size", size, 2, 0.0, 1e6)
            if min(size) <= 0:
                raise fail("size", size, "both sides must be > 0")
        velocity = vector("velocity", velocity, 2, -1e6, 1e6)
        colour = vector("colour", colour, 3, 0.0, 1.0)
        if rate is not None:
            rate = in_range("rate", rate, 0.0, 1e9, low_open=True)
        if density is not None:
            density = in_range("density", density, 0.0, 1e6, low_open=True)
        return Emitter(kind, position, radius, size, velocity, colour, rate, density)

    @property
    def extent(self) -> tuple[float, float]:
        """Half-sizes of the shape."""
        if self.radius is not None:
            return (self.radius, self.radius)
        return (self.size[0] / 2.0, self.size[1] / 2.0)

    def covers(self, width: int, height: int) -> np.ndarray:
        """Boolean (H, W) mask of the cells whose centre lies in the shape (in float32, as the shader)."""
        ys, xs = np.mgrid[0:height, 0:width].astype(np.float32) + np.float32(0.5)
        rx, ry = xs - np.float32(self.position[0]), ys - np.float32(self.position[1])
        if self.radius is not None:
            return rx * rx + ry * ry <= np.float32(self.radius) * np.float32(self.radius)
        ex, ey = np.float32(self.extent[0]), np.float32(self.extent[1])
        return (np.abs(rx) <= ex) & (np.abs(ry) <= ey)

    def bounding_box(self, width: int, height: int) -> tuple[int, int, int, int]:
        """(x0, y0, x1, y1): the cells that may be covered, clipped to the grid."""
        (cx, cy), (ex, ey) = self.position, self.extent
        x0, y0 = max(0, math.floor(cx - ex) - 1), max(0, math.floor(cy - ey) - 1)
        x1, y1 = min(width, math.ceil(cx + ex) + 1), min(height, math.ceil(cy + ey) + 1)
        return x0, y0, x1, y1

    def tiles(self, width: int, height: int) -> tuple[int, int]:
        """(tiles per row, tiles in all) of the bounding box."""
        x0, y0, x1, y1 = self.bounding_box(width, height)
        across = max(1, -(-(x1 - x0) // TILE))
        return across, across * max(1, -(-(y1 - y0) // TILE))

    def pass_kind(self, cells: int) -> tuple[int, float]:
        """(kind, amount) as the emit pass reads them, for an emitter over ``cells`` fluid cells."""
        if self.kind == "source":
            if self.rate is not None:
                return reference.SOURCE_RATE, self.rate / max(cells, 1)
            return reference.SOURCE_FILL, self.density
        if self.rate is not None:
            return reference.SINK_RATE, self.rate / max(cells, 1)
        return reference.SINK_DRAIN, 0.0


def ledger_slots(emitters: list[Emitter], width: int, height: int) -> list[tuple[int, int]]:
    """(first ledger slot, tiles) of every emitter."""
    slots, first = [], 0
    for e in emitters:
        count = e.tiles(width, height)[1]
        slots.append((first, count))
        first += count
    return slots


def table(emitters: list[Emitter], solid: np.ndarray) -> np.ndarray:
    """The emit pass's table, one row an emitter."""
    height, width = solid.shape
    rows = np.zeros(len(emitters), TABLE_DTYPE)
    for row, e, (slot, _) in zip(rows, emitters, ledger_slots(emitters, width, height)):
        kind, amount = e.pass_kind(int((e.covers(width, height) & ~solid).sum()))
        x0, y0, _, _ = e.bounding_box(width, height)
        row["shape"] = (*e.position, *e.extent)
        row["motion"] = (*e.velocity, amount, kind)
        row["colour"] = (*e.colour, CIRCLE if e.radius is not None else RECTANGLE)
        row["tiles"] = (x0, y0, e.tiles(width, height)[0], slot)
    return rows
