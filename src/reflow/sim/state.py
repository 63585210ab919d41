"""The state as the API reads and writes it and as snapshots keep it: the checks of its fields,
shared by :class:`~reflow.sim.Simulation` and reflow.parallel's DistributedSimulation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import checks, reference
from .checks import array, describe, fail, in_range
from .emitters import KINDS, Emitter
from .params import MAX_MAGNITUDE, MAX_MASS, Params

#: The brush's settings, as :meth:`Simulation.set_brush` takes them.
BRUSH_KEYS = ("position", "radius", "velocity", "strength")

#: What :meth:`Simulation.snapshot` records.
SNAPSHOT_KEYS = frozenset(
    [
        "motion",
        "matter",
        "solid",
        "force_field",
        "ledger",
        "emitters",
        "params",
        "step_count",
        "time",
        "time_origin",
        "removed_by_obstacles",
        "retired",
        "brush",
    ]
)

#: What :meth:`Simulation.from_snapshot` needs: snapshots made before the clock kept its origin have none.
REQUIRED_KEYS = SNAPSHOT_KEYS - {"time_origin"}


def velocity_bound(params: Params) -> float:
    """The largest velocity component a state may hold: what the packed storage can store
    (``R / dt``), else :data:`MAX_MAGNITUDE` or, at a small ``dt``, the step's reach ``R / dt``."""
    reach = params.stencil_radius / params.dt
    reach = max(reach, float(np.float32(reach)))  # a velocity stored at the bound reads back in float32
    return reach if params.storage == "packed" else max(MAX_MAGNITUDE, reach)


def state_fields(motion: np.ndarray, matter: np.ndarray, centres: np.ndarray) -> dict[str, np.ndarray]:
    """The fields :meth:`Simulation.read` gives of the raw state of cells whose centres are ``centres``."""
    dims = centres.shape[-1]
    return {
        "position": centres + motion[..., :dims].astype(np.float64),
        "velocity": motion[..., dims:].copy(),
        "mass": matter[..., 0].copy(),
        "colour": matter[..., 1:4].copy(),
    }


def checked_fields(solid: np.ndarray, params: Params, *, mass, velocity, colour, position) -> dict[str, np.ndarray]:
    """The fields given to :meth:`Simulation.write` (None: not given), checked on a grid whose
    obstacles are ``solid``: ``mass``, ``velocity``, ``colour`` and ``offset`` (each position less
    its cell's centre). A ValueError names the first that is not allowed."""
    shape, dims = solid.shape, solid.ndim
    index = checks.index_name(dims)
    updates = {}
    if mass is not None:
        updates["mass"] = array("mass", mass, shape, 0.0, MAX_MASS, indexed=index)
        inside = solid & (updates["mass"] > 0)
        if inside.any():
            where = tuple(int(i) for i in np.argwhere(inside)[0])
            raise fail(
                "mass",
                describe(mass),
                f"obstacle cells hold no mass; {int(inside.sum())} do, first at {index} = {where}",
            )
    if velocity is not None:
        fastest = velocity_bound(params)
        updates["velocity"] = array("velocity", velocity, shape + (dims,), -fastest, fastest, indexed=index)
    if colour is not None:
        updates["colour"] = array("colour", colour, shape + (3,), 0.0, 1.0, indexed=index)
    if position is not None:
        absolute = array("position", position, shape + (dims,), indexed=index)
        offset = absolute - reference.cell_centres(shape)
        outside = np.any(np.abs(offset) > 0.5, axis=-1)
        if outside.any():
            where = tuple(int(k) for k in np.argwhere(outside)[0])
            raise fail(
                "position",
                describe(position),
                f"each position must lie in its own cell [i, i+1] x [j, j+1]{' x [k, k+1]' * (dims == 3)}; "
                f"{int(outside.sum())} do not, first at {index} = {where}: {tuple(map(float, absolute[where]))}",
            )
        updates["offset"] = offset
    return updates


def check_state(
    solid: np.ndarray, motion: np.ndarray, matter: np.ndarray, dims: int, params: Params, whole_grid: bool = True
) -> None:
    """A snapshot's state arrays: what the shaders or :meth:`Simulation.write` wrote, or refused
    with the field that is not; with ``whole_grid``, their total mass too (:func:`check_total_mass`)."""
    shape = solid.shape
    for name, values, width in (("motion", motion, 2 * dims), ("matter", matter, 4)):
        if values.dtype != np.float32 or values.shape != (*shape, width):
            raise fail(name, f"{values.dtype} {values.shape}", f"expected float32 {(*shape, width)}")
        if not np.isfinite(values).all():
            raise fail(name, "not finite", "every value must be finite")
    if solid.dtype != np.bool_:
        raise fail("solid", str(solid.dtype), "expected a bool mask")
    if np.abs(motion[..., :dims]).max(initial=0.0) > 0.5:
        raise fail("motion", "an offset outside its cell", "offsets lie in [-0.5, 0.5]")
    fastest = velocity_bound(params)
    if np.abs(motion[..., dims:]).max(initial=0.0) > fastest:
        raise fail("motion", "a velocity beyond any step's reach", f"velocities lie in [-{fastest:g}, {fastest:g}]")
    mass = matter[..., 0]
    if (mass < 0).any():
        raise fail("matter", "a negative mass", "masses are >= 0")
    if whole_grid:
        check_total_mass(float(mass.sum(dtype=np.float64)), solid.size)
    colour = matter[..., 1:]
    if (colour < 0).any() or (colour > 1).any():
        raise fail("matter", "a colour outside [0, 1]", "colours lie in [0, 1]")
    if (mass[solid] != 0).any():
        raise fail("matter", "mass inside an obstacle", "obstacle cells hold no mass")


def check_total_mass(total: float, cells: int) -> None:
    """Refuse a state of ``total`` mass on a grid of ``cells`` that no run from written states
    reaches: :meth:`Simulation.write` puts at most MAX_MASS in a cell, steps move mass (rounding
    adds a little) and a source adds at most 1e9 a step. Twice that, as its first step overflows."""
    most = 2 * cells * MAX_MASS
    if total > most:
        raise fail(
            "matter",
            f"a total mass of {total:g}",
            f"at most twice {MAX_MASS:g} (MAX_MASS, the most write() puts in a cell) a cell, {most:g} on this grid",
        )


def restored_retired(retired) -> dict[str, float]:
    """A snapshot's table of the mass that retired sources and sinks moved, checked."""
    if not isinstance(retired, dict) or set(retired) != set(KINDS):
        raise fail("retired", retired, f"expected a table of the mass that retired {' and '.join(KINDS)}s moved")
    return {kind: in_range(f"retired.{kind}", value, 0.0, math.inf) for kind, value in retired.items()}


def restored_emitters(records, sides: tuple[int, ...]) -> list[Emitter]:
    """The emitters of a snapshot's records on the grid of ``sides``, checked: each as
    :meth:`Emitter.make` takes it, over a cell of the grid (it was added over one, and keeps covering it)."""
    fields = {f.name for f in dataclasses.fields(Emitter)}
    if not isinstance(records, list) or not all(isinstance(e, dict) and set(e) == fields for e in records):
        raise fail("emitters", records, f"expected a list of sources and sinks, each with {', '.join(sorted(fields))}")
    emitters = [Emitter.make(**e, dims=len(sides)) for e in records]
    for i, emitter in enumerate(emitters):
        if not emitter.covers(tuple(sides[::-1])).any():
            raise fail(
                f"emitters[{i}].position",
                emitter.position,
                f"the {emitter.kind} covers no cell of the {' x '.join(map(str, sides))} grid",
            )
    return emitters


def restored_params(record) -> Params:
    """The :class:`Params` of a snapshot's (or checkpoint manifest's) ``params``, refused where it
    has others or lacks one: a default need not be what the run had (an older reflow's checkpoint,
    written when the defaults were others)."""
    if not isinstance(record, dict):
        raise fail("params", record, "expected a table of parameters")
    names = {f.name for f in dataclasses.fields(Params)}
    if unknown := sorted(set(record) - names):
        raise fail("params", unknown, "not parameters of reflow.Params")
    if missing := sorted(names - set(record)):
        raise fail(
            "params",
            f"without {', '.join(missing)}",
            "expected every parameter of reflow.Params (a checkpoint of an older reflow, whose defaults may differ?)",
        )
    return Params(**record)
