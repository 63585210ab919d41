"""Fields derived from the state, in numpy: twins of what the ``"vorticity"`` and
``"pressure"`` modes of ``render.glsl`` draw, and what :mod:`reflow.io.export` writes.

They take the dict of :meth:`Simulation.read` (``[y, x]`` arrays, vectors ``(x, y)``; the
density, pressure and speed also ``[z, y, x]`` arrays of a 3D grid) and are 0 wherever a
cell holds no fluid (empty and obstacle cells). :func:`plane` cuts the plane that
:meth:`Simulation.render_slice` draws out of a 3D array, in the picture's order.
"""

from __future__ import annotations

import numpy as np

from ..sim import reference
from ..sim.checks import fail, integer
from ..sim.params import Params
from .shading import SLICE_AXES

#: What :meth:`Simulation.read` gives.
STATE_FIELDS = ("mass", "velocity", "colour", "position")
#: What :func:`compute` derives from it.
DERIVED_FIELDS = ("density", "pressure", "vorticity", "speed", "solid")
FIELDS = STATE_FIELDS + DERIVED_FIELDS


def _reference_state(state: dict[str, np.ndarray]) -> reference.State:
    shape = state["mass"].shape
    offset = state["position"] - reference.cell_centres(shape)
    return reference.State(offset, state["velocity"], state["mass"], state["colour"], np.zeros(shape, bool))


def density(state: dict[str, np.ndarray], params: Params) -> np.ndarray:
    """The density the forces pass would see: the SPH sum (``"kernel"``) or the mass (``"cell"``)."""
    return np.where(state["mass"] > 0, reference.sph_density(_reference_state(state), params), 0.0)


def pressure(state: dict[str, np.ndarray], params: Params) -> np.ndarray:
    """The equation of state applied to :func:`density`."""
    return np.where(state["mass"] > 0, reference.equation_of_state(density(state, params), params), 0.0)


def velocity_derivative(velocity: np.ndarray, fluid: np.ndarray, axis: tuple[int, int]) -> np.ndarray:
    """Derivative of ``velocity`` (H, W, 2) along ``axis`` (``(1, 0)``: x, ``(0, 1)``: y) at every cell:
    the central difference between the fluid neighbours on either side, one-sided against the
    cell itself where only one side holds fluid, zero where neither does (empty, obstacle and
    outside cells carry no velocity of the fluid)."""
    shape = fluid.shape
    backward = (-axis[0], -axis[1])
    fluid_padded, velocity_padded = reference.pad(fluid, 1, False), reference.pad(velocity, 1, 0.0)
    ahead_is_fluid = reference.neighbour(fluid_padded, axis, 1, shape)
    behind_is_fluid = reference.neighbour(fluid_padded, backward, 1, shape)
    ahead = np.where(ahead_is_fluid[..., None], reference.neighbour(velocity_padded, axis, 1, shape), velocity)
    behind = np.where(behind_is_fluid[..., None], reference.neighbour(velocity_padded, backward, 1, shape), velocity)
    spacing = (ahead_is_fluid.astype(int) + behind_is_fluid)[..., None]
    return np.where(spacing > 0, (ahead - behind) / np.maximum(spacing, 1), 0.0)


def vorticity(state: dict[str, np.ndarray]) -> np.ndarray:
    """The z-curl ``dvy/dx - dvx/dy`` (positive counter-clockwise), by :func:`velocity_derivative`."""
    fluid = state["mass"] > 0
    velocity = state["velocity"].astype(np.float64)
    curl = velocity_derivative(velocity, fluid, (1, 0))[..., 1] - velocity_derivative(velocity, fluid, (0, 1))[..., 0]
    return np.where(fluid, curl, 0.0)


def speed(state: dict[str, np.ndarray]) -> np.ndarray:
    """``|velocity|``."""
    magnitude = np.linalg.norm(state["velocity"].astype(np.float64), axis=-1)
    return np.where(state["mass"] > 0, magnitude, 0.0)


def plane(values: np.ndarray, axis: str, index: int) -> np.ndarray:
    """The plane of a 3D grid's ``[z, y, x, ...]`` array that :meth:`Simulation.render_slice` draws,
    indexed ``[row, column]`` as its picture (row 0 at the bottom): normal to ``"z"``, ``[y, x]``;
    to ``"x"``, ``[y, depth - 1 - z]`` (seen from +x); to ``"y"``, ``[depth - 1 - z, x]`` (from above)."""
    values = np.asarray(values)
    if axis not in SLICE_AXES:
        raise fail("axis", axis, "choose one of " + ", ".join(repr(a) for a in SLICE_AXES))
    if values.ndim < 3:
        raise fail("values", f"an array of shape {values.shape}", "expected a 3D grid's [z, y, x, ...] array")
    cells = values.shape[2 - SLICE_AXES.index(axis)]
    index = integer(f"index (of axis {axis})", index, 0, cells - 1)
    if axis == "z":
        return values[index]
    if axis == "x":
        return np.swapaxes(values[:, :, index], 0, 1)[:, ::-1]
    return values[:, index, :][::-1]


def plane_velocity(velocity: np.ndarray, axis: str, index: int) -> np.ndarray:
    """The in-plane components of a 3D velocity ``[z, y, x, 3]`` on :func:`plane`'s plane, along the
    picture's columns and rows: ``"z"`` (vx, vy), ``"x"`` (-vz, vy), ``"y"`` (vx, -vz)."""
    v = plane(velocity, axis, index)
    along = {"z": (v[..., 0], v[..., 1]), "x": (-v[..., 2], v[..., 1]), "y": (v[..., 0], -v[..., 2])}[axis]
    return np.stack(along, axis=-1)


def slice_vorticity(state: dict[str, np.ndarray], axis: str, index: int) -> np.ndarray:
    """The vorticity :meth:`Simulation.render_slice` draws: the curl's component along ``axis``, which
    is the 2D :func:`vorticity` of the plane's in-plane velocity (counter-clockwise positive)."""
    velocity = plane_velocity(state["velocity"], axis, index)
    return vorticity({"mass": plane(state["mass"], axis, index), "velocity": velocity})


def field_names(fields) -> tuple[str, ...]:
    """``fields`` (a name or a sequence of distinct names from :data:`FIELDS`) as a tuple."""
    names = (fields,) if isinstance(fields, str) else tuple(fields)
    if not names:
        raise fail("fields", fields, "name at least one of " + ", ".join(FIELDS))
    for name in names:
        if name not in FIELDS:
            raise fail("fields", name, "choose from " + ", ".join(FIELDS))
    if len(set(names)) != len(names):
        raise fail("fields", fields, "name each field once")
    return names


def compute(state: dict[str, np.ndarray], names, params: Params, obstacles: np.ndarray) -> dict[str, np.ndarray]:
    """The fields ``names`` of ``state``: those of :data:`STATE_FIELDS` as they are, the others derived
    (``solid`` is the obstacle mask)."""
    derive = {
        "density": lambda: density(state, params),
        "pressure": lambda: pressure(state, params),
        "vorticity": lambda: vorticity(state),
        "speed": lambda: speed(state),
        "solid": lambda: np.asarray(obstacles, bool),
    }
    return {name: state[name] if name in STATE_FIELDS else derive[name]() for name in field_names(names)}
