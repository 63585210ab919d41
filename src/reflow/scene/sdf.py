"""Signed-distance primitives in numpy, for obstacles and fluid regions in 2D and 3D.

Each function takes ``points``, an array (..., D) of positions ``(x, y[, z])`` in cells
(D = 2 or 3, the same function for both), and returns the signed distance to the shape's
surface: negative inside, positive outside. :func:`inside` turns one into a mask of the
cells whose centre lies in the shape (distance <= 0), as the emitters test their cells.

Scenes combine shapes as cell masks (:mod:`reflow.scene.build`): obstacles are unioned, and
each may subtract shapes and be inverted. A shape's position and sizes are checked (finite,
as many coordinates as the points have, sizes >= 0): a bad one is a ValueError naming it.
"""

from __future__ import annotations

import math

import numpy as np

from ..sim import reference
from ..sim.checks import describe, fail, in_range, vector

#: The axes that cylinders and tori may be aligned with, by name.
AXES = {"x": 0, "y": 1, "z": 2}


def cell_centres(shape) -> np.ndarray:
    """Centres ``(x, y[, z])`` of the cells of a grid of ``shape`` (``[y, x]`` or ``[z, y, x]``)."""
    return reference.cell_centres(shape)


def inside(distance: np.ndarray) -> np.ndarray:
    """The cells whose centre lies in the shape (boundary included)."""
    return distance <= 0.0


def _at(name: str, value, points: np.ndarray) -> np.ndarray:
    """A position or a set of sides with as many coordinates as ``points`` have."""
    return np.array(vector(name, value, points.shape[-1]))


def _length(name: str, value) -> float:
    return in_range(name, value, 0.0, math.inf)


def box(points: np.ndarray, centre, size) -> np.ndarray:
    """An axis-aligned rectangle (2D) or box (3D) of sides ``size`` centred at ``centre``."""
    sides = _at("size", size, points)
    if (sides < 0).any():
        raise fail("size", size, "sides are >= 0")
    q = np.abs(points - _at("centre", centre, points)) - sides / 2.0
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return outside + np.minimum(q.max(axis=-1), 0.0)


def sphere(points: np.ndarray, centre, radius: float) -> np.ndarray:
    """A circle (2D) or ball (3D)."""
    return np.linalg.norm(points - _at("centre", centre, points), axis=-1) - _length("radius", radius)


def capsule(points: np.ndarray, start, end, radius: float) -> np.ndarray:
    """The points within ``radius`` of the segment from ``start`` to ``end`` (a stadium in 2D)."""
    start, end = _at("start", start, points), _at("end", end, points)
    radius = _length("radius", radius)
    segment = end - start
    length2 = float(segment @ segment)
    rel = points - start
    along = np.clip(rel @ segment / length2, 0.0, 1.0) if length2 > 0 else np.zeros(points.shape[:-1])
    return np.linalg.norm(rel - along[..., None] * segment, axis=-1) - radius


def plane(points: np.ndarray, point, normal) -> np.ndarray:
    """The half-space behind the plane through ``point``: ``normal`` points out of the solid
    (a line and a half-plane in 2D)."""
    given = _at("normal", normal, points)
    largest = np.abs(given).max()
    if not 0 < largest < math.inf:
        raise fail("normal", tuple(map(float, given)), "expected a direction: not all zero")
    normal = given / largest  # first, so that a tiny normal's squares do not underflow to 0
    return (points - _at("point", point, points)) @ (normal / np.linalg.norm(normal))


def _split(points: np.ndarray, centre, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """(distance along ``axis``, distance from the axis through ``centre``) of 3D points."""
    if isinstance(axis, bool) or axis not in (0, 1, 2):
        raise fail("axis", axis, "0, 1 or 2 (x, y, z)")
    if points.shape[-1] != 3:
        raise fail("points", describe(points), "cylinders and tori are 3D: expected points (..., 3)")
    rel = points - _at("centre", centre, points)
    across = np.delete(rel, axis, axis=-1)
    return rel[..., axis], np.linalg.norm(across, axis=-1)


def cylinder(points: np.ndarray, centre, radius: float, length: float, axis: int) -> np.ndarray:
    """A 3D cylinder of ``radius`` and ``length`` along ``axis`` (0, 1, 2: x, y, z), centred at ``centre``."""
    along, across = _split(points, centre, axis)
    radius, length = _length("radius", radius), _length("length", length)
    q = np.stack([across - radius, np.abs(along) - length / 2.0], axis=-1)
    return np.linalg.norm(np.maximum(q, 0.0), axis=-1) + np.minimum(q.max(axis=-1), 0.0)


def torus(points: np.ndarray, centre, radius: float, tube: float, axis: int) -> np.ndarray:
    """A 3D ring: the points within ``tube`` of the circle of ``radius`` about ``axis`` through ``centre``."""
    along, across = _split(points, centre, axis)
    return np.hypot(across - _length("radius", radius), along) - _length("tube", tube)
