"""The simulation: the state on the GPU, the step, sources and sinks, diagnostics, pictures.

The host is thin: :meth:`Simulation.step` only binds buffers and dispatches the
passes; nothing is read back inside it. Programs are compiled and buffers
allocated when the simulation is built or its discrete options change.
"""

from __future__ import annotations

import contextlib
import dataclasses
import difflib
import functools
import math
import os
import sys
import threading
import warnings

import moderngl
import numpy as np

from ..gpu import compute_program, get_context, read_buffer
from ..gpu.context import current, is_software, make_current
from ..gpu.shaders import linear_groups, set_uniforms
from ..gpu.timing import pass_seconds
from ..render import shading
from ..render.camera import Camera
from ..render.colormap import SAMPLES_EACH, glsl_samples
from . import checks, reference, storage
from .checks import GRID_SIDES, array, choice, fail, grid_sides, in_range, integer, shown, vector
from .clock import MAX_STEPS, Clocked, restored_clock
from .emitters import (
    CIRCLE,
    WORKGROUP,
    Emitter,
    Paint,
    covered_fluid_cells,
    fluid_cells_under,
    ledger_slots,
    table,
    uncovered_warnings,
)
from .params import MAX_MAGNITUDE, SAFETY_MARGIN, Params, field_names, stability_warning
from .state import (
    BRUSH_KEYS,
    REQUIRED_KEYS,
    check_state,
    checked_fields,
    restored_emitters,
    restored_params,
    restored_retired,
    state_fields,
)

#: Steps a dispatch of the pipelines that run whole steps in one (shaders/fused.glsl, its BLOCK_STEPS;
#: shaders/streamed.glsl).
STEPS_PER_DISPATCH = {"fused": 1, "blocked": 2, "streamed": 1}
FUSED_TILE = 16  # the side of the fused pipeline's square work-groups
#: The streamed pipeline's strips: columns a work-group (by stencil radius, so that its rows of
#: shared memory stay within the 32 KiB that GL promises), and at most STRIP_ROWS rows, fewer
#: down to MIN_STRIP_ROWS while the grid gives fewer than STREAM_GROUPS work-groups (2,048 of 128
#: columns fill the 270,000 invocations an H100 runs at once).
STREAM_LANES = {1: 128, 2: 64}
STRIP_ROWS, MIN_STRIP_ROWS, STREAM_GROUPS = 64, 8, 2048
#: Cells an invocation of the separate passes takes along the last axis (shaders/include/column.glsl),
#: by renderer: the same step bit for bit whatever the length. A column of 16 reads each plane of
#: neighbours once for its 16 cells, 1.5-2.2x faster on llvmpipe than one cell an invocation; on
#: an H100 a column of 8 was 2.2x slower than one cell of an earlier step (8192², fp32), and a
#: 3D column of 8 did not get through its first steps in 130 s (BENCHMARKS.md).
COLUMN_CELLS = {"software": 16, "gpu": 1}
REDUCE_GROUPS = 1024  # most work-groups of the diagnostics reduction
MOMENTS = 7  # the reduce pass's row: mass, kinetic energy, momentum x, y, z, max speed, filled cells
MAX_SPEED, FILLED = 5, 6  # where the row holds the largest speed (a maximum, not a sum) and the filled cells
PICTURE_WORKGROUP = 16  # the picture passes' work-groups are 16 x 16 pixels


def _has_density_pass(p: Params) -> bool:
    """The "kernel" estimator needs its own pass (and buffer) unless a whole step is one dispatch."""
    return p.pipeline == "separate" and p.density_estimator == "kernel"


def diagnostics_of(sim, moments: np.ndarray, injected: float, removed: float) -> dict[str, object]:
    """:meth:`Simulation.diagnostics` of ``sim`` (a simulation of any kind) from its row of
    :data:`MOMENTS` over all its cells and its ledger's totals."""
    return {
        "step": sim.step_count,
        "time": sim.time,
        "mass": float(moments[0]),
        "kinetic_energy": float(moments[1]),
        "momentum": tuple(float(m) for m in moments[2 : 2 + sim.dimensions]),
        "max_speed": float(moments[MAX_SPEED]),
        "filled_fraction": float(moments[FILLED]) / sim.cells,
        "injected": float(injected),
        "removed": float(removed),
    }


def step_halo(params: Params) -> int:
    """How far a whole step reaches: density, forces and the gather each reach ``R`` further
    (the forces read the mass itself with the "cell" estimator)."""
    return params.stencil_radius * (3 if params.density_estimator == "kernel" else 2)


class NotCopied:
    """A simulation holds GPU buffers, which a copy (or a pickle) would share: refused, saying what
    makes an independent one."""

    independent = "save() and load()"

    def __copy__(self):
        raise TypeError(
            f"{self._called()} is not copied: it holds GPU buffers, which a copy would share; "
            f"{self.independent} make an independent one"
        )

    def __deepcopy__(self, memo):
        return self.__copy__()

    def __reduce__(self):
        return self.__copy__()


class UnknownParameterError(TypeError, ValueError):
    """A parameter name that :class:`Params` does not have."""


def check_parameter_names(changes: dict) -> None:
    """Refuse names that are no parameter of :class:`Params`, suggesting the nearest."""
    known = set(field_names())
    unknown = sorted(set(changes) - known, key=str)
    if unknown:
        close = [m for name in unknown for m in difflib.get_close_matches(str(name), sorted(known), 1)]
        hint = f"did you mean {', '.join(map(repr, close))}? " if close else ""
        raise UnknownParameterError(
            f"unknown parameter(s) {', '.join(map(str, unknown))}: {hint}the parameters are {', '.join(sorted(known))}"
        )


def check_context(ctx) -> None:
    """Refuse a ``ctx`` argument that is no moderngl context."""
    if ctx is not None and not isinstance(ctx, moderngl.Context):
        raise TypeError(f"ctx = {shown(ctx)} is not allowed: expected a moderngl.Context, or None for this thread's")


def grid_arguments(depth, params) -> tuple:
    """``(depth, params)`` of ``Simulation(w, h, depth, params)``, where a :class:`Params` or dict
    third is a 2D grid's parameters."""
    if not isinstance(depth, (Params, dict)):
        return depth, params
    if params is not None:
        raise TypeError(
            f"params = {shown(params)} is not allowed: the third argument (a 2D grid's parameters) gave them already"
        )
    return None, depth


def make_params(params: Params | dict | None, changes: dict, dims: int) -> Params:
    """The parameters of ``Simulation(..., params, **changes)`` on a grid of ``dims`` dimensions."""
    if isinstance(params, dict):
        params, changes = None, {**params, **changes}
    check_parameter_names(changes)
    if params is not None and not isinstance(params, Params):
        raise fail("params", params, "expected a reflow.Params, a dict of parameters, or keyword parameters")
    if params is None:
        return Params(**changes, dim=dims)
    if changes or params.dim != dims:
        return params.replace(**changes, dim=dims)
    return params


class Simulation(Clocked, NotCopied):
    """A reintegration-tracking SPH fluid on a ``width`` x ``height`` grid, or in 3D on a
    ``width`` x ``height`` x ``depth`` grid of voxels.

    ``Simulation(w, h, stiffness=0.2)``, ``Simulation(w, h, Params(...))`` or
    ``Simulation(w, h, d, ...)``; keyword parameters override those of a given
    :class:`Params`. Arrays are indexed ``[y, x]`` (3D: ``[z, y, x]``) with row 0 at the
    bottom; vectors are ``(x, y)`` (``(x, y, z)``), y up; positions are absolute grid
    coordinates (cell ``(i, j)`` spans ``[i, i+1] x [j, j+1]``).

    Attributes: ``grid_size`` ((w, h) or (w, h, d)), ``width``, ``height``, ``depth`` (None in 2D),
    ``dimensions``, ``shape`` (the arrays' shape, ``grid_size`` reversed), ``cells``,
    ``step_count`` and ``time`` (advanced by :meth:`step`), ``ctx`` (the moderngl context) and
    ``scene`` (the scene it was built from, or None).
    """

    independent = "Simulation.from_snapshot(sim.snapshot()), or save() and load(),"

    def __init__(
        self,
        width: int,
        height: int,
        depth: int | None = None,
        params: Params | None = None,
        *,
        ctx: moderngl.Context | None = None,
        **kwargs,
    ):
        depth, params = grid_arguments(depth, params)
        check_context(ctx)
        self.ctx = ctx or get_context()
        try:
            make_current(self.ctx)
        except RuntimeError as error:
            raise RuntimeError(f"ctx = {self.ctx!r} is not allowed: {error}") from None
        self._home = (os.getpid(), threading.current_thread())  # where its GL context is current
        info = self.ctx.info
        self.dimensions = 2 if depth is None else 3
        workgroup = WORKGROUP[self.dimensions]
        largest = [int(groups) * side for groups, side in zip(info["GL_MAX_COMPUTE_WORK_GROUP_COUNT"], workgroup)]
        self.grid_size = grid_sides(width, height, depth, largest)
        self.width, self.height = self.grid_size[:2]
        self.depth = None if depth is None else self.grid_size[2]
        self.shape = self.grid_size[::-1]  # of every array: [y, x] or [z, y, x]
        self.cells = math.prod(self.grid_size)
        self._tiles = (-(-self.width // FUSED_TILE), -(-self.height // FUSED_TILE), 1)
        self._column = COLUMN_CELLS["software" if is_software(info["GL_RENDERER"]) else "gpu"]
        columns = [-(-n // t) for n, t in zip(self.grid_size[:-1], workgroup)]
        columns.append(-(-self.grid_size[-1] // (workgroup[-1] * self._column)))
        self._column_groups = tuple(columns + [1] * (3 - len(columns)))
        self._params = self._make_params(params, kwargs)
        if message := stability_warning(self._params):  # before anything is allocated: an error filter leaks nothing
            self._warn(message, 2)
        largest_element = storage.motion_bytes(self._params.storage, self.dimensions)
        max_block = int(info["GL_MAX_SHADER_STORAGE_BLOCK_SIZE"])
        if self.cells * largest_element > max_block:
            raise ValueError(
                f"{' x '.join(GRID_SIDES[: self.dimensions])} = {' x '.join(map(str, self.grid_size))} = {self.cells} "
                f"cells is not allowed on {info['GL_RENDERER']}: its largest storage buffer ({max_block} bytes) "
                f"holds at most {max_block // largest_element} cells of the {self._params.storage} storage"
            )
        self._programs: dict[str, moderngl.ComputeShader] = {}
        self._uniform_owner = object()  # marks the programs whose uniforms hold this simulation's values
        self._emitters: list[Emitter] = []
        self._emitter_slots: list[tuple[int, int]] = []  # (first ledger slot, tiles) per emitter
        self._removed_by_obstacles = 0.0
        self._solid = np.zeros(self.shape, bool)
        self._force_field: np.ndarray | None = None
        self._brush = self._no_brush()
        self._retired = {"source": 0.0, "sink": 0.0}  # the mass removed emitters added or took away, >= 0
        self._force_buffer: moderngl.Buffer | None = None
        self.scene = None  # the Scene it was built from, if any: kept in checkpoints

        self._motion: list[moderngl.Buffer] = []
        self._matter: list[moderngl.Buffer] = []
        self._solid_buffer = self._density = None
        self._released = False
        self._allocate(
            np.zeros(self.shape + (2 * self.dimensions,), np.float32), np.zeros(self.shape + (4,), np.float32)
        )
        self._emitter_buffer: moderngl.Buffer | None = None
        self._ledger: moderngl.Buffer | None = None
        self._reduce_groups = min(REDUCE_GROUPS, -(-self.cells // math.prod(workgroup)))
        self._partials = self.ctx.buffer(reserve=self._reduce_groups * MOMENTS * 8)
        self._pixels: moderngl.Buffer | None = None
        self._build_programs()

    # --- storage ------------------------------------------------------------------

    def _allocate(self, motion: np.ndarray, matter: np.ndarray) -> None:
        """Buffers for the storage and pipeline in use, holding ``motion`` and ``matter``."""
        for buffer in (*self._motion, *self._matter, self._solid_buffer, self._density):
            if buffer is not None:
                buffer.release()
        p, cells = self._params, self.cells
        packed = p.storage == "packed"
        motion_bytes = storage.motion_bytes(p.storage, self.dimensions)
        matter_bytes = storage.state_bytes(p.storage, self.dimensions) - motion_bytes
        # packed 2D cells live in the motion buffers alone, with their obstacle flags
        self._motion = [self.ctx.buffer(reserve=cells * motion_bytes) for _ in range(2)]
        self._matter = [self.ctx.buffer(reserve=max(cells * matter_bytes, 4)) for _ in range(2)]
        # which of the two motion and the two matter buffers hold the state now
        self._motion_now, self._matter_now = 0, 0
        self._solid_buffer = (
            self.ctx.buffer(reserve=4) if packed else self.ctx.buffer(self._solid.astype(np.uint32).tobytes())
        )
        self._density = self.ctx.buffer(reserve=cells * 4 if _has_density_pass(p) else 4)
        self._write_raw(motion, matter)

    @staticmethod
    def memory_bytes_per_cell(params: Params) -> int:
        """GPU memory a cell: two copies of the state, obstacle flags and the density buffer if used."""
        s = params.storage
        return (
            2 * storage.state_bytes(s, params.dim) + storage.obstacle_bytes(s) + (4 if _has_density_pass(params) else 0)
        )

    def bytes_per_cell_step(self) -> int:
        """Compulsory memory traffic of one step (without the emit pass), bytes a cell: each cell's data
        read once and written once a pass; the neighbours' reads are taken to hit the cache."""
        p = self._params
        state, obstacles = storage.state_bytes(p.storage, p.dim), storage.obstacle_bytes(p.storage)
        kernel = p.density_estimator == "kernel"
        if p.pipeline in STEPS_PER_DISPATCH:
            # a dispatch moves one fused step's traffic, one step a dispatch where sources or sinks act
            return (state + obstacles + state) // (1 if self._emitters else STEPS_PER_DISPATCH[p.pipeline])
        density = state + 4 if kernel else 0
        forces = state + obstacles + (4 if kernel else 0) + storage.motion_bytes(p.storage, p.dim)
        return density + forces + 2 * state

    # --- parameters ---------------------------------------------------------------

    def _make_params(self, params: Params | dict | None, changes: dict) -> Params:
        params = make_params(params, changes, self.dimensions)
        self._check_groups(f"pipeline = {params.pipeline!r}", self._dispatch_groups(params), "choose 'separate'")
        return params

    def _dispatch_groups(self, p: Params) -> tuple[int, int, int]:
        """The work-groups of one dispatch of ``p``'s pipeline."""
        if p.pipeline == "streamed":
            return self._strip_groups(p)[1]
        return self._tiles if p.pipeline in STEPS_PER_DISPATCH else self._column_groups

    def _check_groups(self, what: str, groups: tuple[int, int, int], remedy: str) -> None:
        """Refuse a dispatch beyond the renderer's work-group counts, which would silently do nothing."""
        largest = tuple(int(n) for n in self.ctx.info["GL_MAX_COMPUTE_WORK_GROUP_COUNT"])
        if any(n > most for n, most in zip(groups, largest)):
            raise ValueError(
                f"{what} is not allowed for {' x '.join(map(str, self.grid_size))} cells on "
                f"{self.ctx.info['GL_RENDERER']}: it needs {groups} work-groups and the renderer "
                f"allows at most {largest}; {remedy}"
            )

    @property
    def params(self) -> Params:
        """The validated parameters (immutable; change them with :meth:`set_params`)."""
        return self._params

    def set_params(self, params: Params | None = None, **changes) -> Params:
        """Validate and apply new parameters between steps; recompiles only if a discrete option changed.

        The state is kept; the packed storage holds velocities up to ``R / dt``, so a longer step
        clips faster components to the new bound (the step's own clamp, ``max_speed``, is tighter).
        A ``dt`` beyond what the brush's strength allows (:meth:`set_brush`) is refused."""
        self._require_live()
        new = self._make_params(params or self._params, changes)
        old = self._params
        strength = self._brush[1][1]
        if strength * new.dt > 1.0:
            raise fail(
                "dt",
                new.dt,
                f"the brush's strength {strength:g} allows dt <= {1.0 / strength:g} (strength * dt <= 1): "
                "weaken or lift it with set_brush first",
            )
        discrete = (
            "stencil_radius",
            "density_estimator",
            "equation_of_state",
            "negative_pressure",
            "pipeline",
            "storage",
        )
        if message := stability_warning(new):  # before the change: a warning made an error changes nothing
            self._warn(message, 2)
        rebuild = any(getattr(new, k) != getattr(old, k) for k in discrete)
        relayout = any(getattr(new, k) != getattr(old, k) for k in ("storage", "pipeline", "density_estimator"))
        rescale = new.storage == "packed" and self._velocity_scale(new) != self._velocity_scale(old)
        state = self._read_raw() if relayout or rescale else None
        if new.dt != old.dt:
            self._dt_changes()
        self._params = new
        if relayout or rescale:
            self._allocate(*state)
        if rebuild:
            self._build_programs()
        else:
            self._upload_uniforms()
        return new

    @staticmethod
    def _velocity_scale(p: Params) -> float:
        return storage.velocity_scale(p.stencil_radius, p.dt)

    def shader_defines(self) -> dict[str, object]:
        """The ``#define`` values every pass is compiled with now (discrete parameters and shared
        constants), for programs of one's own such as the viewer's, which read the state likewise."""
        p = self._params
        group = WORKGROUP[self.dimensions] + (1,)
        return {
            "DIMENSIONS": self.dimensions,
            "WORKGROUP_X": group[0],
            "WORKGROUP_Y": group[1],
            "WORKGROUP_Z": group[2],
            "STENCIL_RADIUS": p.stencil_radius,
            "DENSITY_ESTIMATOR_KERNEL": int(p.density_estimator == "kernel"),
            "EQUATION_OF_STATE_TAIT": int(p.equation_of_state == "tait"),
            "CLIP_NEGATIVE_PRESSURE": int(p.negative_pressure == "clip"),
            "SAFETY_MARGIN": repr(SAFETY_MARGIN),
            "DENSITY_FLOOR": repr(reference.DENSITY_FLOOR),
            "MAX_DENSITY_RATIO": repr(reference.MAX_DENSITY_RATIO),
            "VISCOSITY_SOFTENING": repr(reference.VISCOSITY_SOFTENING),
            "MIN_DISTANCE": repr(reference.MIN_DISTANCE),
            "FORCE_FIELD": int(self._force_field is not None),
            "STORAGE_PACKED": int(p.storage == "packed"),
            "STORAGE_TEXTURES": 0,
            "FRAGMENT_PASS": 0,
            "COLORMAP_SAMPLES": glsl_samples(),
            "COLORMAP_SAMPLES_EACH": SAMPLES_EACH,
            # sizes and indices that the host shares with the passes
            "STEP_HALO": step_halo(p),
            "FUSED_TILE": FUSED_TILE,
            "PICTURE_WORKGROUP": PICTURE_WORKGROUP,
            "MOMENTS": MOMENTS,
            "MOMENT_MAX_SPEED": MAX_SPEED,
            "MOMENT_FILLED": FILLED,
            "SOURCE_RATE": reference.SOURCE_RATE,
            "SOURCE_FILL": reference.SOURCE_FILL,
            "PAINT_FILL": reference.PAINT_FILL,
            "SINK_RATE": reference.SINK_RATE,
            "SHAPE_CIRCLE": CIRCLE,
        }

    def _build_programs(self):
        self._require_live()
        defines = self.shader_defines()
        names = ["emit", "reduce", "render"] + (["raymarch"] if self.dimensions == 3 else [])
        pipeline = self._params.pipeline
        if pipeline == "streamed":
            names.append("streamed")
            defines["STREAM_LANES"] = STREAM_LANES[self._params.stencil_radius]
        elif pipeline in STEPS_PER_DISPATCH:
            names.append("fused")
            defines["BLOCK_STEPS"] = STEPS_PER_DISPATCH[pipeline]
        self._programs = {name: compute_program(self.ctx, f"{name}.glsl", defines) for name in names}
        self._strip_rows, self._strip_dispatch = self._strip_groups(self._params)
        if pipeline not in STEPS_PER_DISPATCH:
            separate = ["forces", "reintegrate"] + (["density"] if _has_density_pass(self._params) else [])
            columns = {**defines, "COLUMN": self._column}
            self._programs.update({name: compute_program(self.ctx, f"{name}.glsl", columns) for name in separate})
        self._upload_uniforms()

    def uniform_values(self) -> dict[str, object]:
        """The values of every pass's uniforms."""
        p = self._params
        return {
            "grid_size": self.grid_size,
            "dt": p.dt,
            "diffusion_radius": p.diffusion_radius,
            "kernel_radius": p.kernel_radius,
            "rest_density": p.rest_density,
            "stiffness": p.stiffness,
            "exponent": p.exponent,
            "max_pressure": reference.max_pressure(p),
            "viscosity": p.viscosity,
            "gravity": p.gravity,
            "max_reach": p.max_reach,
            "velocity_scale": self._velocity_scale(p),
            "brush_centre": self._brush[0],
            "brush_shape": self._brush[1],
            "brush_velocity": self._brush[2],
            "strip_rows": self._strip_rows,
            # a whole grid: set, since a slab (reflow.parallel) on the same context shares the programs
            "slab_origin": 0,
            "halo_rows": (0, 0),
        }

    def _strip_groups(self, p: Params) -> tuple[int, tuple[int, int, int]]:
        """The streamed pipeline's rows a strip and its dispatch's work-groups (shaders/streamed.glsl)."""
        across = -(-self.width // (STREAM_LANES[p.stencil_radius] - 2 * step_halo(p)))
        rows = STRIP_ROWS
        while rows > MIN_STRIP_ROWS and across * -(-self.height // rows) < STREAM_GROUPS:
            rows //= 2
        return rows, (across, -(-self.height // rows), 1)

    def _upload_uniforms(self):
        self._require_live()
        set_uniforms(self._programs.values(), self.uniform_values())
        for program in self._programs.values():
            program.extra = self._uniform_owner

    def _claim_programs(self):
        """Compiled programs are shared by every simulation with the same defines
        (``gpu/shaders.py``), and a uniform keeps the value last set: give them this
        simulation's values again if another one set them since."""
        for program in self._programs.values():
            if program.extra is not self._uniform_owner:
                self._upload_uniforms()
                return

    # --- the step -----------------------------------------------------------------

    def _bind_state(self, motion_out: moderngl.Buffer | None = None, matter_out: moderngl.Buffer | None = None):
        """Bind the state for a pass; the public method that runs it has called :meth:`_require_live`
        (once a call, not a pass: the step loop pays nothing for it)."""
        self._claim_programs()
        self._motion[self._motion_now].bind_to_storage_buffer(0)
        self._matter[self._matter_now].bind_to_storage_buffer(1)
        if motion_out is not None:
            motion_out.bind_to_storage_buffer(2)
        if matter_out is not None:
            matter_out.bind_to_storage_buffer(3)
        self._solid_buffer.bind_to_storage_buffer(4)
        self._density.bind_to_storage_buffer(5)
        if self._force_buffer is not None:
            self._force_buffer.bind_to_storage_buffer(8)

    def bind_state(self) -> None:
        """Bind the current state to the storage-buffer bindings that ``shaders/include/layout.glsl``
        declares (motion 0, matter 1, obstacles 4, density 5, force field 8), for a program of one's
        own that reads it where it lies, e.g. the viewer's fragment shader. Nothing is copied."""
        self._require_live()
        self._bind_state()

    def _barrier(self):
        self.ctx.memory_barrier(moderngl.SHADER_STORAGE_BARRIER_BIT)

    def _emit(self, only: int | None = None):
        emit = self._programs["emit"]
        self._bind_state()
        self._emitter_buffer.bind_to_storage_buffer(6)
        self._ledger.bind_to_storage_buffer(7)
        for index, (_, tiles) in enumerate(self._emitter_slots):
            if only is not None and index != only:
                continue
            emit["emitter_index"].value = index
            emit.run(*linear_groups(tiles))
            self._barrier()

    def _density_pass(self):
        self._bind_state()
        self._programs["density"].run(*self._column_groups)
        self._barrier()

    def _forces(self):
        self._bind_state(motion_out=self._motion[1 - self._motion_now])
        self._programs["forces"].run(*self._column_groups)
        self._barrier()

    def _reintegrate(self):
        self._claim_programs()
        # the forces pass's output is the input; the old motion buffer takes the result
        self._motion[1 - self._motion_now].bind_to_storage_buffer(0)
        self._matter[self._matter_now].bind_to_storage_buffer(1)
        self._motion[self._motion_now].bind_to_storage_buffer(2)
        self._matter[1 - self._matter_now].bind_to_storage_buffer(3)
        self._programs["reintegrate"].run(*self._column_groups)
        self._barrier()
        self._matter_now = 1 - self._matter_now

    def _whole_steps(self, steps: int = 1):
        """``steps`` (1 ... STEPS_PER_DISPATCH) whole steps in one dispatch."""
        self._bind_state(motion_out=self._motion[1 - self._motion_now], matter_out=self._matter[1 - self._matter_now])
        if self._params.pipeline == "streamed":
            self._programs["streamed"].run(*self._strip_dispatch)
        else:
            program = self._programs["fused"]
            program["block_steps"].value = steps
            program.run(*self._tiles)
        self._barrier()
        self._motion_now, self._matter_now = 1 - self._motion_now, 1 - self._matter_now

    def passes(self) -> list[tuple[str, callable]]:
        """The passes of one step, in order, as (name, run) pairs; the "blocked" pipeline's pass
        here runs a single step (:meth:`step` runs two a dispatch where it can). Each run makes
        the simulation's context current first, as every public call does."""
        self._require_live()
        return [(name, functools.partial(self._checked_run, run)) for name, run in self._passes()]

    def _checked_run(self, run: callable) -> None:
        self._require_live()
        run()

    def _passes(self) -> list[tuple[str, callable]]:
        """:meth:`passes` unchecked, for :meth:`step`, which checks once a call."""
        passes = [("emit", self._emit)] if self._emitters else []
        if self._params.pipeline in STEPS_PER_DISPATCH:
            return passes + [(self._params.pipeline, self._whole_steps)]
        if "density" in self._programs:
            passes.append(("density", self._density_pass))
        return passes + [("forces", self._forces), ("reintegrate", self._reintegrate)]

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps on the GPU (emit, density, forces, reintegration); nothing is read back.

        The "blocked" pipeline runs two steps a dispatch and the remainder in one more; with
        sources or sinks, which act between every two steps, it runs one step a dispatch. An
        interrupted call (Ctrl-C) counts the steps it finished; in the one it was in, the sources
        and sinks may have acted already (what they moved counted), the motion not."""
        self._require_live()
        n = self._checked_steps(n)
        per_dispatch = STEPS_PER_DISPATCH.get(self._params.pipeline, 1)
        done = 0
        try:
            if per_dispatch > 1 and not self._emitters:
                blocks, rest = divmod(n, per_dispatch)
                for _ in range(blocks):
                    self._whole_steps(per_dispatch)
                    done += per_dispatch
                if rest:
                    self._whole_steps(rest)
                    done += rest
            else:
                passes = [run for _, run in self._passes()]
                for _ in range(n):
                    for run in passes:
                        run()
                    done += 1
        finally:
            self._advance(done)

    def timed_step(self) -> dict[str, float]:
        """One step, with the GPU time of each pass in milliseconds (GL timer queries; see
        :mod:`reflow.gpu.timing` for renderers without them)."""
        self._require_live()
        self._checked_steps(1)
        (seconds,), _ = pass_seconds(self.ctx, self.passes(), 1)
        times = {name: value * 1e3 for name, value in seconds.items()}
        self._advance(1)
        return times

    # --- state in and out ---------------------------------------------------------

    def _read_raw(self) -> tuple[np.ndarray, np.ndarray]:
        """The state as (motion, matter) float32 arrays: (..., 2 * dimensions) and (..., 4),
        see sim/storage.py."""
        self._require_live()
        dims, packed = self.dimensions, self._params.storage == "packed"
        motion = read_buffer(self.ctx, self._motion[self._motion_now])
        if packed:
            words = np.frombuffer(motion, np.uint32).reshape(self.shape + (4 if dims == 2 else 3,))
            if dims == 3:
                matter = np.frombuffer(read_buffer(self.ctx, self._matter[self._matter_now]), np.uint32).reshape(
                    self.shape + (2,)
                )
                words = np.concatenate([words, matter], axis=-1)
            return storage.unpack(words, self._velocity_scale(self._params))
        matter = np.frombuffer(read_buffer(self.ctx, self._matter[self._matter_now]), np.float32).reshape(
            self.shape + (4,)
        )
        motion = np.frombuffer(motion, np.float32).reshape(self.shape + (4 * (dims - 1),))
        if dims == 3:  # (offset, 0, velocity, 0)
            motion = np.concatenate([motion[..., 0:3], motion[..., 4:7]], axis=-1)
        return motion, matter

    def _write_raw(self, motion: np.ndarray, matter: np.ndarray) -> None:
        dims = self.dimensions
        if self._params.storage == "packed":
            words = storage.pack(motion, matter, self._solid, self._velocity_scale(self._params))
            if dims == 2:
                self._motion[self._motion_now].write(words)
            else:
                self._motion[self._motion_now].write(np.ascontiguousarray(words[..., :3]))
                self._matter[self._matter_now].write(np.ascontiguousarray(words[..., 3:]))
            return
        if dims == 3:
            padded = np.zeros(self.shape + (8,), np.float32)
            padded[..., 0:3], padded[..., 4:7] = motion[..., 0:3], motion[..., 3:6]
            motion = padded
        self._motion[self._motion_now].write(np.ascontiguousarray(motion, np.float32))
        self._matter[self._matter_now].write(np.ascontiguousarray(matter, np.float32))

    def read(self) -> dict[str, np.ndarray]:
        """The state: ``position`` (H, W, 2) float64, ``velocity`` (H, W, 2), ``mass`` (H, W), ``colour``
        (H, W, 3); in 3D (D, H, W, 3), (D, H, W, 3), (D, H, W), (D, H, W, 3)."""
        return state_fields(*self._read_raw(), reference.cell_centres(self.shape))

    def write(self, *, mass=None, velocity=None, colour=None, position=None) -> None:
        """Replace any subset of the fields (same shapes as :meth:`read`); the others are kept.

        Mass must lie in [0, MAX_MASS] and be absent from obstacle cells, velocity components
        within :func:`velocity_bound` (with the packed storage, the ``R / dt`` it can store),
        colour in [0, 1], and each position inside its own cell. A cell holding less than about
        1e-30 keeps its averages (velocity, colour, position) only to float32's subnormal precision."""
        dims = self.dimensions
        updates = checked_fields(
            self._solid, self._params, mass=mass, velocity=velocity, colour=colour, position=position
        )
        motion, matter = (a.copy() for a in self._read_raw())
        if "offset" in updates:
            motion[..., :dims] = updates["offset"]
        if "velocity" in updates:
            motion[..., dims:] = updates["velocity"]
        if "mass" in updates:
            matter[..., 0] = updates["mass"]
        if "colour" in updates:
            matter[..., 1:4] = updates["colour"]
        self._write_raw(motion, matter)

    @property
    def _index_name(self) -> str:
        return checks.index_name(self.dimensions)

    def set_obstacles(self, mask) -> None:
        """Mark solid cells from a boolean array of the grid's shape. Fluid already there is
        removed and counted in :meth:`removed_mass`."""
        solid = checks.mask("mask", mask, self.shape, indexed=self._index_name)
        covered = [fluid_cells_under(e, solid) for e in self._emitters]
        for message in uncovered_warnings(self._emitters, covered):  # before: a warning made an error changes nothing
            self._warn(message, 2)
        motion, matter = (a.copy() for a in self._read_raw())
        self._removed_by_obstacles += float(matter[..., 0][solid].astype(np.float64).sum())
        matter[solid] = 0.0
        motion[solid] = 0.0
        self._solid = solid
        self._write_raw(motion, matter)  # the packed storage keeps the obstacle flags in its cells
        if self._params.storage == "fp32":
            self._solid_buffer.write(solid.astype(np.uint32).tobytes())
        if self._emitters:
            self._upload_emitters()

    def _warn(self, message: str, stacklevel: int) -> None:
        """Say ``message`` as ``warnings.warn(message, stacklevel)`` in the caller would."""
        warnings.warn(message, stacklevel=stacklevel + 1)

    def set_force_field(self, field) -> None:
        """An acceleration field (H, W, 2) (3D: (D, H, W, 3)), added to gravity in every cell, or None
        to remove it."""
        self._require_live()
        checked = None
        if field is not None:  # checked before anything changes, so that a refused field loses nothing
            shape = self.shape + (self.dimensions,)
            checked = array("force_field", field, shape, -1e6, 1e6, indexed=self._index_name).astype(np.float32)
        if self._force_buffer is not None:
            self._force_buffer.release()
            self._force_buffer = None
        self._force_field = checked
        if checked is not None:
            padded = checked  # a vec4 a cell in 3D (include/layout.glsl)
            if self.dimensions == 3:
                padded = np.concatenate([padded, np.zeros(self.shape + (1,), np.float32)], axis=-1)
            self._force_buffer = self.ctx.buffer(np.ascontiguousarray(padded).tobytes())
        self._build_programs()

    def _no_brush(self):
        zero = (0.0,) * self.dimensions
        return zero, (1.0, 0.0), zero

    def set_brush(self, position=None, radius: float = 8.0, velocity=None, strength: float = 0.2) -> None:
        """The mouse brush: within ``radius`` of ``position`` the velocity relaxes towards
        ``velocity`` (default: at rest) at ``strength`` per unit time (smooth falloff);
        ``position=None`` lifts it. Checkpoints keep it, as they keep the force field."""
        self._require_live()
        if position is None:
            self._brush = self._no_brush()
        else:
            dims = self.dimensions
            centre = vector("position", position, dims, -1e6, 1e6)
            radius = in_range("radius", radius, 0.0, 1e6, low_open=True)
            strength = in_range("strength", strength, 0.0, 1.0 / self._params.dt)
            fastest = max(MAX_MAGNITUDE, self._params.largest_speed)  # the step's own, at a small dt
            velocity = vector("velocity", (0.0,) * dims if velocity is None else velocity, dims, -fastest, fastest)
            self._brush = (centre, (radius, strength), velocity)
        self._upload_uniforms()

    @property
    def brush(self) -> dict | None:
        """The brush's position, radius, velocity and strength (:meth:`set_brush`), or None when lifted."""
        centre, (radius, strength), velocity = self._brush
        if strength <= 0.0:
            return None
        return {"position": list(centre), "radius": radius, "velocity": list(velocity), "strength": strength}

    @property
    def force_field(self) -> np.ndarray | None:
        """Copy of the acceleration field, or None."""
        return None if self._force_field is None else self._force_field.copy()

    @property
    def obstacles(self) -> np.ndarray:
        """Copy of the boolean obstacle mask (the grid's shape)."""
        return self._solid.copy()

    # --- sources and sinks --------------------------------------------------------

    def add_source(
        self, position, radius=None, *, size=None, velocity=None, colour=(1.0, 1.0, 1.0), rate=None, density=None
    ) -> Emitter:
        """Add a circular (``radius``) or rectangular (``size=(w, h)``) source centred at ``position``;
        in 3D a sphere or a box (``size=(w, h, d)``).

        Give at most one of ``rate`` (mass per step, spread evenly over its fluid cells)
        or ``density`` (each cell is filled up to this mass every step); with neither, it
        fills to :attr:`Params.rest_mass`, the mass a cell of fluid at rest holds at zero pressure.
        Its cells take the source's ``velocity``; colour mixes by mass."""
        emitter = Emitter.source(position, radius, size, velocity, colour, rate, density, self._params)
        self._check_covered(emitter)
        if message := emitter.too_fast(self._params):  # before it is added: a warning made an error adds none
            self._warn(message, 2)
        self._append_emitter(emitter)
        return emitter

    def add_sink(self, position, radius=None, *, size=None, rate=None) -> Emitter:
        """Add a circular or rectangular sink: removes ``rate`` mass per step spread over its
        cells (never more than they hold), or everything in them when ``rate`` is None."""
        emitter = Emitter.make("sink", position, radius, size, rate=rate, dims=self.dimensions)
        return self._add_emitter(emitter)

    def _add_emitter(self, emitter: Emitter, what: str | None = None) -> Emitter:
        self._check_covered(emitter, what)
        self._append_emitter(emitter)
        return emitter

    def _check_covered(self, emitter: Emitter, what: str | None = None) -> None:
        covered_fluid_cells(emitter, self._solid, what)

    def _append_emitter(self, emitter: Emitter, index: int | None = None) -> None:
        """Put ``emitter`` in the emit pass's table (at ``index`` of its order; default: last) with ledger
        slots of its own, keeping the others' sums."""
        self._require_live()
        old = self._read_ledger()
        sums = [old[first : first + count] for first, count in self._emitter_slots]
        index = len(self._emitters) if index is None else index
        self._emitters.insert(index, emitter)
        self._emitter_slots = ledger_slots(self._emitters, self.shape)
        sums.insert(index, np.zeros(self._emitter_slots[index][1], np.float64))
        if self._ledger is not None:
            self._ledger.release()
        self._ledger = self.ctx.buffer(np.concatenate(sums).tobytes())
        self._upload_emitters()

    def _replace_emitter(self, emitter: Emitter, new: Emitter) -> Emitter:
        """Put ``new`` in the place of ``emitter`` in the emit order (where emitters overlap, the later
        acts on what the earlier left); what ``emitter`` moved stays counted."""
        index = self._emitter_index(emitter)
        self._check_covered(new)
        if message := new.too_fast(self._params):  # before: a warning made an error changes nothing
            self._warn(message, 3)
        self.remove_emitter(emitter)
        self._append_emitter(new, index)
        return new

    def _emitter_index(self, emitter: Emitter) -> int:
        index = next((i for i, e in enumerate(self._emitters) if e is emitter), None)
        if index is None:
            raise fail("emitter", emitter, "not an emitter of this simulation")
        return index

    def _upload_emitters(self):
        if self._emitter_buffer is not None:
            self._emitter_buffer.release()
        self._emitter_buffer = self.ctx.buffer(table(self._emitters, self._solid).tobytes())

    @property
    def emitters(self) -> tuple[Emitter, ...]:
        """The sources and sinks, in the order they were added, which is the order they act in: where
        they overlap, a later one acts on what the earlier left (a sink added after a source drains
        the cells they share, a source added after a sink refills them)."""
        return tuple(self._emitters)

    def _read_ledger(self) -> np.ndarray:
        self._require_live()
        if self._ledger is None:
            return np.zeros(0, np.float64)
        return np.frombuffer(read_buffer(self.ctx, self._ledger), np.float64)  # the emit pass adds to it

    def remove_emitter(self, emitter: Emitter) -> None:
        """Stop a source or sink; what it added or removed stays counted."""
        index = self._emitter_index(emitter)
        ledger = self._read_ledger()
        first, count = self._emitter_slots[index]
        moved = float(ledger[first : first + count].sum())  # a sink's ledger counts what it took as < 0
        self._retired[emitter.kind] += moved if emitter.kind == "source" else -moved
        self._emitters.pop(index)
        self._emitter_slots = ledger_slots(self._emitters, self.shape)
        self._ledger.release()
        kept = np.concatenate([ledger[:first], ledger[first + count :]])
        self._ledger = self.ctx.buffer(kept.tobytes()) if kept.size else None
        if self._emitters:
            self._upload_emitters()

    def paint(self, position, radius: float, *, colour=(1.0, 1.0, 1.0), density=None, velocity=None) -> float:
        """Fill a disc (a ball in 3D) with fluid up to ``density`` (default: :attr:`Params.rest_mass`, at rest
        at zero pressure) now; returns the mass added, which :meth:`injected_mass` counts. The mass added
        moves at ``velocity`` (default: at rest) and ``colour``, mixed by mass with the fluid it joins (a
        cell full already keeps its motion; sources instead set their cells' velocity)."""
        density = self._params.rest_mass if density is None else density
        source = Emitter.make("source", position, radius, None, velocity, colour, None, density, self.dimensions)
        emitter = Paint.of(source)
        if message := emitter.too_fast(self._params):  # before: a warning made an error paints nothing
            self._warn(message, 2)
        self._add_emitter(emitter, "painted disc" if self.dimensions == 2 else "painted ball")
        before = self._retired["source"]
        self._emit(only=len(self._emitters) - 1)
        self.remove_emitter(emitter)
        return self._retired["source"] - before

    def _ledger_total(self, kind: str) -> float:
        ledger = self._read_ledger()
        return float(
            sum(ledger[s : s + n].sum() for e, (s, n) in zip(self._emitters, self._emitter_slots) if e.kind == kind)
        )

    # --- diagnostics --------------------------------------------------------------

    def injected_mass(self) -> float:
        """Mass added by all sources since they were added."""
        return self._ledger_total("source") + self._retired["source"]

    def removed_mass(self) -> float:
        """Mass removed by all sinks, and by obstacles placed over fluid."""
        return -self._ledger_total("sink") + self._retired["sink"] + self._removed_by_obstacles

    def moments(self) -> np.ndarray:
        """The reduce pass's row of :data:`MOMENTS` over the cells (a slab's: its owned cells): sums,
        but the largest speed a maximum."""
        self._require_live()
        self._bind_state()
        self._partials.bind_to_storage_buffer(6)
        self._programs["reduce"].run(self._reduce_groups, 1, 1)
        self._barrier()
        rows = np.frombuffer(self._partials.read(), np.float64).reshape(self._reduce_groups, MOMENTS)
        moments = rows.sum(axis=0)
        moments[MAX_SPEED] = rows[:, MAX_SPEED].max()
        return moments

    def diagnostics(self) -> dict[str, float]:
        """Total mass, kinetic energy, momentum, max speed and filled fraction, reduced on the GPU.

        ``max_speed`` is the largest ``|v|`` of a cell holding mass: up to ``sqrt(dimensions)``
        times ``Params.max_speed``, which clamps each component."""
        return diagnostics_of(self, self.moments(), self.injected_mass(), self.removed_mass())

    def total_mass(self) -> float:
        """``sum m``, as :meth:`diagnostics` gives it."""
        return self.diagnostics()["mass"]

    def kinetic_energy(self) -> float:
        """``sum 1/2 m |v|^2``."""
        return self.diagnostics()["kinetic_energy"]

    def momentum(self) -> tuple[float, ...]:
        """``sum m v`` as (x, y) or (x, y, z)."""
        return self.diagnostics()["momentum"]

    # --- rendering ----------------------------------------------------------------

    def render(
        self,
        mode: str = "colour",
        *,
        origin: str = "lower",
        colormap: str | None = None,
        scale: float | None = None,
        camera: Camera | None = None,
        size: tuple[int, int] | None = None,
        background=None,
        opacity: float | None = None,
    ) -> np.ndarray:
        """A picture drawn by a shader: (H, W, 3) uint8, row 0 at the bottom like every array of
        reflow; ``origin="upper"`` gives image order (row 0 at the top).

        In 2D, one pixel a cell. Modes: ``"colour"`` (the dye, dimmed where the cell is less than full:
        below :attr:`Params.rest_mass`); through a colour map, ``"density"`` (each cell's own: its mass
        times :attr:`Params.lattice_density`, the density of uniform fluid of such cells, so that
        fluid at rest draws at ``rest_density``), ``"speed"`` (dimmed where the cell is less than full),
        ``"vorticity"`` (the curl ``dvy/dx - dvx/dy``: ``-scale`` at the bottom of the map, 0 in the
        middle, ``+scale`` at the top) and ``"pressure"`` (the equation of state of the density that
        the params' estimator gives now; tension draws as the bottom of the map).
        :mod:`reflow.render.fields` computes the same fields in numpy. Empty cells are black,
        obstacles grey.

        In 3D, the grid ray-marched from ``camera`` (a :class:`reflow.render.Camera`; default
        ``Camera()``) into a picture of ``size = (width, height)`` pixels (default 512 x 512): the
        fluid as a coloured fog, ``opacity`` its absorption per cell at the rest density (default
        1: a full cell lets ``exp(-opacity)`` of the light through), coloured by the mode and lit
        where its mass changes (the free surface); obstacles opaque grey, lit by their faces; the
        ``background`` colour (RGB in [0, 1], default black) behind. The modes are those of 2D but
        ``"vorticity"``, which has a direction: :meth:`render_slice` draws it on a plane.

        ``colormap`` is one of :data:`reflow.render.colormap.COLORMAP_NAMES` (default: coolwarm
        for vorticity, inferno otherwise); ``scale`` is the value at the top of the map
        (default: :meth:`default_render_scale`)."""
        choice("origin", origin, ("lower", "upper"))
        if self.dimensions == 2:
            for name, value in (("camera", camera), ("size", size), ("background", background), ("opacity", opacity)):
                if value is not None:
                    raise fail(name, value, "a 2D picture has one pixel a cell; cameras and their options are for 3D")
            uniforms = shading.shading_uniforms(self._params, self.grid_size, mode, colormap=colormap, scale=scale)
            return self._draw("render", uniforms, (self.width, self.height), origin)
        if mode == "vorticity":
            raise fail("mode", mode, "vorticity is drawn on a plane in 3D: use render_slice(axis, index, 'vorticity')")
        picture = shading.picture_size(size)
        uniforms = shading.shading_uniforms(self._params, self.grid_size, mode, colormap=colormap, scale=scale)
        uniforms.update(shading.volume_uniforms(self.grid_size, camera, picture[0] / picture[1], background, opacity))
        uniforms["picture_size"] = picture
        return self._draw("raymarch", uniforms, picture, origin)

    def render_slice(
        self,
        axis: str,
        index: int | None = None,
        mode: str = "colour",
        *,
        origin: str = "lower",
        colormap: str | None = None,
        scale: float | None = None,
    ) -> np.ndarray:
        """The flat picture of one plane of a 3D grid, one pixel a cell, in the modes of 2D
        :meth:`render`: the plane normal to ``axis`` (``"x"``, ``"y"`` or ``"z"``) through cell
        ``index`` of that axis (default: the middle one), seen from the axis's positive side as the
        orbit camera sees it. ``"z"``: columns x, rows y, (H, W, 3), as a 2D grid; ``"x"``: columns
        z from the front (depth - 1) on the left to the back (0), rows y, (H, D, 3); ``"y"``:
        columns x, rows z from the front at the bottom to the back at the top, (D, W, 3), a view
        from above. Its vorticity is the curl's component along ``axis``, positive
        counter-clockwise in the picture; the density of the ``"kernel"`` estimator sums over
        neighbours in 3D. :func:`reflow.render.fields.plane`
        cuts the same plane out of an array."""
        choice("origin", origin, ("lower", "upper"))
        uniforms = shading.shading_uniforms(self._params, self.grid_size, mode, colormap=colormap, scale=scale)
        uniforms.update(shading.slice_uniforms(self.grid_size, axis, index))
        return self._draw("render", uniforms, shading.slice_size(self.grid_size, axis), origin)

    def _draw(self, program_name: str, uniforms: dict[str, object], size: tuple[int, int], origin: str) -> np.ndarray:
        """Run a picture pass (one invocation a pixel) and read back its (height, width, 3) picture."""
        self._require_live()
        self._claim_programs()
        program = self._programs[program_name]
        set_uniforms([program], uniforms)
        width, height = size
        groups = (-(-width // PICTURE_WORKGROUP), -(-height // PICTURE_WORKGROUP), 1)
        self._check_groups(f"a picture of {width} x {height} pixels", groups, "draw a smaller one")
        needed = width * height * 4
        if self._pixels is None or self._pixels.size < needed:  # grown only, so rendering reuses it
            if self._pixels is not None:
                self._pixels.release()
            self._pixels = self.ctx.buffer(reserve=needed)
        self._bind_state()
        self._pixels.bind_to_storage_buffer(6)
        program.run(*groups)
        self._barrier()
        image = np.frombuffer(self._pixels.read(size=needed), np.uint8).reshape(height, width, 4)[..., :3]
        return np.ascontiguousarray(image[::-1] if origin == "upper" else image)

    def default_render_scale(self, mode: str) -> float:
        """The value :meth:`render` puts at the top of the map of ``mode`` unless told
        (:func:`reflow.render.shading.default_scale`)."""
        return shading.default_scale(mode, self._params)

    # --- restart ------------------------------------------------------------------

    def snapshot(self) -> dict:
        """Everything an exact restart needs: the raw state buffers and the host's records."""
        motion, matter = self._read_raw()
        return {
            "motion": motion.copy(),
            "matter": matter.copy(),
            "solid": self._solid.copy(),
            "force_field": self.force_field,
            "ledger": self._read_ledger().copy(),
            "emitters": [dataclasses.asdict(e) for e in self._emitters],
            "params": dataclasses.asdict(self._params),
            "step_count": self.step_count,
            "time": self.time,
            "time_origin": [self._clock.origin_time, self._clock.origin_step],
            "removed_by_obstacles": self._removed_by_obstacles,
            "retired": dict(self._retired),
            "brush": self.brush,
        }

    @classmethod
    def from_snapshot(cls, snapshot: dict, *, ctx: moderngl.Context | None = None) -> Simulation:
        """The simulation of a :meth:`snapshot`: stepping it gives bit for bit what the original would."""
        check_context(ctx)
        if not isinstance(snapshot, dict):
            raise fail("snapshot", snapshot, "expected the dict of Simulation.snapshot()")
        if missing := sorted(REQUIRED_KEYS - set(snapshot)):
            raise ValueError(
                f"snapshot = a dict without {', '.join(missing)} is not allowed: expected the dict of Simulation.snapshot()"
            )
        solid = np.asarray(snapshot["solid"])
        if solid.ndim not in (2, 3):
            raise fail(
                "solid", f"shape {solid.shape}", "expected a mask of shape (height, width) or (depth, height, width)"
            )
        sides = solid.shape[::-1]  # (width, height[, depth])
        params = restored_params(snapshot["params"])
        motion, matter = (np.asarray(snapshot[key]) for key in ("motion", "matter"))
        check_state(solid, motion, matter, len(sides), params)
        step_count = integer("step_count", snapshot["step_count"], 0, MAX_STEPS)
        clock = restored_clock(snapshot["time"], step_count, snapshot.get("time_origin"), params.dt)
        removed = in_range("removed_by_obstacles", snapshot["removed_by_obstacles"], 0.0, math.inf)
        retired = restored_retired(snapshot["retired"])
        emitters = restored_emitters(snapshot["emitters"], sides)
        slots = ledger_slots(emitters, motion.shape[:-1])
        ledger = np.asarray(snapshot["ledger"])
        needed = slots[-1][0] + slots[-1][1] if slots else 0
        if ledger.dtype != np.float64 or ledger.shape != (needed,) or not np.isfinite(ledger).all():
            raise fail(
                "ledger",
                f"{ledger.dtype} {ledger.shape}",
                f"expected {needed} finite float64 sums, one for each work-group tile the emitters span",
            )
        for emitter, (first, count) in zip(emitters, slots):
            sums = ledger[first : first + count]
            if (sums < 0).any() if emitter.kind == "source" else (sums > 0).any():
                gives = "injected" if emitter.kind == "source" else "removed"
                raise fail(
                    "ledger", f"a {emitter.kind} that {gives} a negative mass", "sources add mass, sinks take it"
                )
        brush = snapshot["brush"]
        if brush is not None and (not isinstance(brush, dict) or set(brush) != set(BRUSH_KEYS)):
            raise fail("brush", brush, f"expected None or a table of {', '.join(BRUSH_KEYS)}")

        sim = cls(*sides[:2], sides[2] if len(sides) == 3 else None, params, ctx=ctx)
        sim._solid = solid.astype(bool)
        if sim._params.storage == "fp32":
            sim._solid_buffer.write(sim._solid.astype(np.uint32).tobytes())
        sim._write_raw(motion, matter)
        if snapshot["force_field"] is not None:
            try:
                sim.set_force_field(snapshot["force_field"])
            except ValueError:
                sim.release()
                raise
        if emitters:
            sim._emitters = emitters
            sim._emitter_slots = slots
            sim._ledger = sim.ctx.buffer(np.ascontiguousarray(ledger).tobytes())
            sim._upload_emitters()
        if brush is not None:
            try:
                sim.set_brush(**brush)
            except ValueError:
                sim.release()
                raise
        sim._steps, sim._clock = step_count, clock
        sim._removed_by_obstacles = removed
        sim._retired = retired
        return sim

    def save(self, path) -> None:
        """Write a checkpoint (``.npz``) atomically; see :mod:`reflow.io.checkpoint`."""
        from ..io.checkpoint import save

        save(self, path)

    @classmethod
    def load(cls, path, *, ctx: moderngl.Context | None = None) -> Simulation:
        """The simulation saved in a checkpoint."""
        from ..io.checkpoint import load

        return load(path, ctx=ctx)

    def release(self) -> None:
        """Free the GPU buffers now rather than when the object is collected; the simulation
        refuses any further use."""
        if self._released:
            return
        self._check_home()  # from another thread it would free that thread's buffers of the same names
        self._released = True
        if isinstance(self.ctx.mglo, moderngl.InvalidObject):  # its context, released, took the buffers
            return
        with current(self.ctx):  # a collection may come in the middle of another simulation's work
            for buffer in self._buffers():
                if buffer is not None:
                    buffer.release()

    def _buffers(self) -> tuple[moderngl.Buffer | None, ...]:
        """Every GPU buffer it holds (None: not made)."""
        return (
            self._force_buffer,
            *self._motion,
            *self._matter,
            self._solid_buffer,
            self._density,
            self._partials,
            self._emitter_buffer,
            self._ledger,
            self._pixels,
        )

    def __del__(self):
        # collected unreleased: free the buffers where the context is current (not at exit, when it may be gone)
        home = getattr(self, "_home", None)
        if getattr(self, "_released", True) or sys.is_finalizing() or home != (os.getpid(), threading.current_thread()):
            return
        with contextlib.suppress(Exception):  # nothing can be raised from a collection
            self.release()

    def _require_live(self):
        """Refuse a released simulation or another thread's; make its context current."""
        if self._released:
            raise RuntimeError(f"{self._called()} was released: its GPU buffers are gone; make a new one")
        self._check_home()
        try:
            make_current(self.ctx)
        except RuntimeError as error:
            raise RuntimeError(f"{self._called()}: {error}; make a new simulation") from None

    def _check_home(self):
        if self._home != (os.getpid(), threading.current_thread()):
            where = "process" if self._home[0] != os.getpid() else "thread"
            raise RuntimeError(
                f"{self._called()} was made in another {where}: its OpenGL context is current only in the "
                f"thread that made it; make a simulation in this {where} (save() and load() carry a state over)"
            )

    def _called(self) -> str:
        """What the user made, for messages."""
        return f"Simulation({', '.join(map(str, self.grid_size))})"

    def __repr__(self) -> str:
        sides = ", ".join(map(str, self.grid_size))
        released = ", released" if self._released else ""
        return f"Simulation({sides}, step={self.step_count}, params={self._params}{released})"
