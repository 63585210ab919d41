"""The simulation: the state on the GPU, the step, sources and sinks, diagnostics, rendering.

The host is thin: :meth:`Simulation.step` only binds buffers and dispatches the
passes; nothing is read back inside it. Programs are compiled and buffers
allocated when the simulation is built or its discrete options change.
"""

from __future__ import annotations

import dataclasses

import moderngl
import numpy as np

from ..gpu import compute_program, get_context
from ..gpu.shaders import set_uniforms
from ..gpu.timing import gpu_seconds
from ..render.colormap import COLORMAP_NAMES, glsl_samples
from . import reference, storage
from .emitters import TILE, Emitter, ledger_slots, table
from .params import SAFETY_MARGIN, Params, field_names
from .validate import array, choice, describe, fail, in_range, integer, vector

WORKGROUP = TILE  # local size of every 2D pass (include/grid.glsl)
REDUCE_GROUPS = 1024  # most work-groups of the diagnostics reduction
LARGEST_BUFFER_ELEMENT = 16  # bytes per cell of the largest single buffer (a vec4)
RENDER_MODES = ("colour", "density", "speed", "vorticity", "pressure")
#: The colour map of each mode but "colour" (which draws the dye) unless one is given.
DEFAULT_COLORMAPS = {"density": "inferno", "speed": "inferno", "vorticity": "coolwarm", "pressure": "inferno"}


def _has_density_pass(p: Params) -> bool:
    """The "kernel" estimator needs its own pass (and buffer) unless the step is fused."""
    return p.pipeline == "separate" and p.density_estimator == "kernel"


class UnknownParameterError(TypeError, ValueError):
    """A parameter name that :class:`Params` does not have."""


class Simulation:
    """A 2D reintegration-tracking SPH fluid on a ``width`` x ``height`` grid.

    ``Simulation(w, h, stiffness=0.3)`` or ``Simulation(w, h, Params(...))``; keyword
    parameters override those of a given :class:`Params`. Arrays are indexed
    ``[y, x]`` with row 0 at the bottom; vectors are ``(x, y)``; positions are
    absolute grid coordinates (cell ``(i, j)`` spans ``[i, i+1] x [j, j+1]``).
    """

    def __init__(
        self, width: int, height: int, params: Params | None = None, *, ctx: moderngl.Context | None = None, **kwargs
    ):
        self.ctx = ctx or get_context()
        info = self.ctx.info
        largest_side = int(info["GL_MAX_COMPUTE_WORK_GROUP_COUNT"][0]) * WORKGROUP
        self.width = integer("width", width, 1, largest_side)
        self.height = integer("height", height, 1, largest_side)
        cells = self.width * self.height
        max_block = int(info["GL_MAX_SHADER_STORAGE_BLOCK_SIZE"])
        if cells * LARGEST_BUFFER_ELEMENT > max_block:
            raise ValueError(
                f"width x height = {self.width} x {self.height} = {cells} cells is not allowed on "
                f"{info['GL_RENDERER']}: its largest storage buffer ({max_block} bytes) holds at most "
                f"{max_block // LARGEST_BUFFER_ELEMENT} cells"
            )
        self._params = self._make_params(params, kwargs)
        self._programs: dict[str, moderngl.ComputeShader] = {}
        self._emitters: list[Emitter] = []
        self._emitter_slots: list[tuple[int, int]] = []  # (first ledger slot, tiles) per emitter
        self._removed_by_obstacles = 0.0
        self._solid = np.zeros((self.height, self.width), bool)
        self._force_field: np.ndarray | None = None
        self._brush = ((0.0, 0.0, 1.0, 0.0), (0.0, 0.0))  # (x, y, radius, strength), velocity
        self._retired = {"source": 0.0, "sink": 0.0}  # ledger totals of removed emitters
        self._force_buffer: moderngl.Buffer | None = None
        self.step_count = 0
        self.time = 0.0
        self.scene = None  # the Scene it was built from, if any: kept in checkpoints

        self._motion: list[moderngl.Buffer] = []
        self._matter: list[moderngl.Buffer] = []
        self._solid_buffer = self._density = None
        zeros = np.zeros((self.height, self.width, 4), np.float32)
        self._allocate(zeros, zeros)
        self._emitter_buffer: moderngl.Buffer | None = None
        self._ledger: moderngl.Buffer | None = None
        self._reduce_groups = min(REDUCE_GROUPS, -(-cells // (WORKGROUP * WORKGROUP)))
        self._partials = self.ctx.buffer(reserve=self._reduce_groups * 6 * 8)
        self._pixels: moderngl.Buffer | None = None
        self._groups = (-(-self.width // WORKGROUP), -(-self.height // WORKGROUP), 1)
        self._build_programs()

    # --- storage ------------------------------------------------------------------

    def _allocate(self, motion: np.ndarray, matter: np.ndarray) -> None:
        """Buffers for the storage and pipeline in use, holding ``motion`` and ``matter``."""
        for buffer in (*self._motion, *self._matter, self._solid_buffer, self._density):
            if buffer is not None:
                buffer.release()
        p, cells = self._params, self.width * self.height
        packed = p.storage == "packed"
        # packed cells live in the motion buffers alone, with their obstacle flags
        self._motion = [self.ctx.buffer(reserve=cells * 16) for _ in range(2)]
        self._matter = [self.ctx.buffer(reserve=4 if packed else cells * 16) for _ in range(2)]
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
        return 2 * storage.state_bytes(s) + storage.obstacle_bytes(s) + (4 if _has_density_pass(params) else 0)

    def bytes_per_cell_step(self) -> int:
        """Compulsory memory traffic of one step (without sources), bytes a cell: each cell's data
        read once and written once a pass; the neighbours' reads are taken to hit the cache."""
        p = self._params
        state, obstacles = storage.state_bytes(p.storage), storage.obstacle_bytes(p.storage)
        kernel = p.density_estimator == "kernel"
        if p.pipeline == "fused":
            return state + obstacles + state
        density = state + 4 if kernel else 0
        forces = state + obstacles + (4 if kernel else 0) + 16  # writes the motion, or the whole packed cell
        return density + forces + 2 * state

    # --- parameters ---------------------------------------------------------------

    @staticmethod
    def _make_params(params: Params | None, changes: dict) -> Params:
        known = set(field_names())
        unknown = sorted(set(changes) - known)
        if unknown:
            raise UnknownParameterError(
                f"unknown parameter(s) {', '.join(unknown)}: the parameters are {', '.join(sorted(known))}"
            )
        if isinstance(params, dict):
            params, changes = None, {**params, **changes}
        if params is not None and not isinstance(params, Params):
            raise fail("params", params, "expected a reflow.Params, a dict of parameters, or keyword parameters")
        if params is None:
            return Params(**changes)
        return params.replace(**changes) if changes else params

    @property
    def params(self) -> Params:
        """The validated parameters (immutable; change them with :meth:`set_params`)."""
        return self._params

    def set_params(self, params: Params | None = None, **changes) -> Params:
        """Validate and apply new parameters between steps; recompiles only if a discrete option changed."""
        new = self._make_params(params or self._params, changes)
        old = self._params
        discrete = ("stencil_radius", "density_estimator", "equation_of_state", "negative_pressure", "pipeline")
        discrete += ("storage",)
        rebuild = any(getattr(new, k) != getattr(old, k) for k in discrete)
        relayout = any(getattr(new, k) != getattr(old, k) for k in ("storage", "pipeline", "density_estimator"))
        rescale = new.storage == "packed" and self._velocity_scale(new) != self._velocity_scale(old)
        state = self._read_raw() if relayout or rescale else None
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
        return {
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
        }

    def _build_programs(self):
        defines = self.shader_defines()
        names = ["emit", "reduce", "render"]
        if self._params.pipeline == "fused":
            names.append("fused")
        else:
            names += ["forces", "reintegrate"] + (["density"] if _has_density_pass(self._params) else [])
        self._programs = {name: compute_program(self.ctx, f"{name}.glsl", defines) for name in names}
        self._upload_uniforms()

    def uniform_values(self) -> dict[str, object]:
        """The values of every pass's uniforms."""
        p = self._params
        return {
            "grid_size": (self.width, self.height),
            "dt": p.dt,
            "diffusion_radius": p.diffusion_radius,
            "kernel_radius": p.kernel_radius,
            "rest_density": p.rest_density,
            "stiffness": p.stiffness,
            "exponent": p.exponent,
            "viscosity": p.viscosity,
            "gravity": p.gravity,
            "max_reach": min(p.dt * p.max_speed, p.stencil_radius - p.diffusion_radius - SAFETY_MARGIN),
            "velocity_scale": self._velocity_scale(p),
            "brush": self._brush[0],
            "brush_velocity": self._brush[1],
            "filled_threshold": 0.0,
        }

    def _upload_uniforms(self):
        set_uniforms(self._programs.values(), self.uniform_values())

    # --- the step -----------------------------------------------------------------

    def _bind_state(self, motion_out: moderngl.Buffer | None = None, matter_out: moderngl.Buffer | None = None):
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
            emit.run(tiles, 1, 1)
            self._barrier()

    def _density_pass(self):
        self._bind_state()
        self._programs["density"].run(*self._groups)
        self._barrier()

    def _forces(self):
        self._bind_state(motion_out=self._motion[1 - self._motion_now])
        self._programs["forces"].run(*self._groups)
        self._barrier()

    def _reintegrate(self):
        # the forces pass's output is the input; the old motion buffer takes the result
        self._motion[1 - self._motion_now].bind_to_storage_buffer(0)
        self._matter[self._matter_now].bind_to_storage_buffer(1)
        self._motion[self._motion_now].bind_to_storage_buffer(2)
        self._matter[1 - self._matter_now].bind_to_storage_buffer(3)
        self._programs["reintegrate"].run(*self._groups)
        self._barrier()
        self._matter_now = 1 - self._matter_now

    def _fused(self):
        self._bind_state(motion_out=self._motion[1 - self._motion_now], matter_out=self._matter[1 - self._matter_now])
        self._programs["fused"].run(*self._groups)
        self._barrier()
        self._motion_now, self._matter_now = 1 - self._motion_now, 1 - self._matter_now

    def passes(self) -> list[tuple[str, callable]]:
        """The passes of one step, in order, as (name, run) pairs."""
        passes = [("emit", self._emit)] if self._emitters else []
        if self._params.pipeline == "fused":
            return passes + [("fused", self._fused)]
        if "density" in self._programs:
            passes.append(("density", self._density_pass))
        return passes + [("forces", self._forces), ("reintegrate", self._reintegrate)]

    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps on the GPU (emit, density, forces, reintegration); nothing is read back."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
            raise fail("n", n, "expected an integer number of steps >= 0")
        passes = [run for _, run in self.passes()]
        for _ in range(n):
            for run in passes:
                run()
        self.step_count += n
        self.time += n * self._params.dt

    def timed_step(self) -> dict[str, float]:
        """One step, with the GPU time of each pass in milliseconds (GL timer queries; see
        :mod:`reflow.gpu.timing` for renderers without them)."""
        times = {}
        for name, run in self.passes():
            times[name] = gpu_seconds(self.ctx, run)[0] * 1e3
        self.step_count += 1
        self.time += self._params.dt
        return times

    # --- state in and out ---------------------------------------------------------

    def _read_raw(self) -> tuple[np.ndarray, np.ndarray]:
        """The state as (motion, matter), two (H, W, 4) float32 arrays (see sim/storage.py)."""
        shape = (self.height, self.width, 4)
        if self._params.storage == "packed":
            words = np.frombuffer(self._motion[self._motion_now].read(), np.uint32).reshape(shape)
            return storage.unpack(words, self._velocity_scale(self._params))
        motion = np.frombuffer(self._motion[self._motion_now].read(), np.float32).reshape(shape)
        matter = np.frombuffer(self._matter[self._matter_now].read(), np.float32).reshape(shape)
        return motion, matter

    def _write_raw(self, motion: np.ndarray, matter: np.ndarray) -> None:
        if self._params.storage == "packed":
            words = storage.pack(motion, matter, self._solid, self._velocity_scale(self._params))
            self._motion[self._motion_now].write(words.tobytes())
        else:
            self._motion[self._motion_now].write(np.ascontiguousarray(motion, np.float32).tobytes())
            self._matter[self._matter_now].write(np.ascontiguousarray(matter, np.float32).tobytes())

    def _centres(self) -> np.ndarray:
        ys, xs = np.mgrid[0 : self.height, 0 : self.width]
        return np.stack([xs, ys], axis=-1) + 0.5

    def read(self) -> dict[str, np.ndarray]:
        """The state: ``position`` (H, W, 2) float64, ``velocity`` (H, W, 2), ``mass`` (H, W), ``colour`` (H, W, 3)."""
        motion, matter = self._read_raw()
        return {
            "position": self._centres() + motion[..., 0:2].astype(np.float64),
            "velocity": motion[..., 2:4].copy(),
            "mass": matter[..., 0].copy(),
            "colour": matter[..., 1:4].copy(),
        }

    def write(self, *, mass=None, velocity=None, colour=None, position=None) -> None:
        """Replace any subset of the fields (same shapes as :meth:`read`); the others are kept.

        Mass must be >= 0 and absent from obstacle cells, colour in [0, 1], and each
        position inside its own cell."""
        h, w = self.height, self.width
        updates = {}
        if mass is not None:
            updates["mass"] = array("mass", mass, (h, w), 0.0, 1e30)
            inside = self._solid & (updates["mass"] > 0)
            if inside.any():
                where = tuple(int(i) for i in np.argwhere(inside)[0])
                raise fail(
                    "mass",
                    describe(mass),
                    f"obstacle cells hold no mass; {int(inside.sum())} do, first at [y, x] = {where}",
                )
        if velocity is not None:
            updates["velocity"] = array("velocity", velocity, (h, w, 2), -1e6, 1e6)
        if colour is not None:
            updates["colour"] = array("colour", colour, (h, w, 3), 0.0, 1.0)
        if position is not None:
            absolute = array("position", position, (h, w, 2))
            offset = absolute - self._centres()
            outside = np.any(np.abs(offset) > 0.5, axis=-1)
            if outside.any():
                j, i = (int(k) for k in np.argwhere(outside)[0])
                raise fail(
                    "position",
                    describe(position),
                    f"each position must lie in its own cell [i, i+1] x [j, j+1]; {int(outside.sum())} do not, "
                    f"first at [y, x] = ({j}, {i}): {tuple(absolute[j, i])}",
                )
            updates["offset"] = offset
        motion, matter = (a.copy() for a in self._read_raw())
        if "offset" in updates:
            motion[..., 0:2] = updates["offset"]
        if "velocity" in updates:
            motion[..., 2:4] = updates["velocity"]
        if "mass" in updates:
            matter[..., 0] = updates["mass"]
        if "colour" in updates:
            matter[..., 1:4] = updates["colour"]
        self._write_raw(motion, matter)

    def set_obstacles(self, mask) -> None:
        """Mark solid cells from a boolean (H, W) array. Fluid already there is removed and
        counted in :meth:`removed_mass`."""
        array = np.asarray(mask)
        if array.dtype.kind not in "biu" or array.shape != (self.height, self.width):
            raise fail(
                "mask",
                describe(mask),
                f"expected a boolean array of shape {(self.height, self.width)} (indexed [y, x])",
            )
        if array.dtype.kind != "b" and not np.isin(array, (0, 1)).all():
            raise fail("mask", describe(mask), "expected booleans (or 0/1)")
        solid = array.astype(bool)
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

    def set_force_field(self, field) -> None:
        """An acceleration field (H, W, 2), added to gravity in every cell, or None to remove it."""
        if self._force_buffer is not None:
            self._force_buffer.release()
            self._force_buffer = None
        if field is None:
            self._force_field = None
        else:
            shape = (self.height, self.width, 2)
            self._force_field = array("force_field", field, shape, -1e6, 1e6).astype(np.float32)
            self._force_buffer = self.ctx.buffer(self._force_field.tobytes())
        self._build_programs()

    def set_brush(self, position=None, radius: float = 8.0, velocity=(0.0, 0.0), strength: float = 0.2) -> None:
        """The mouse brush: within ``radius`` of ``position`` the velocity relaxes towards
        ``velocity`` at ``strength`` per unit time (smooth falloff); ``position=None`` lifts it."""
        if position is None:
            self._brush = ((0.0, 0.0, 1.0, 0.0), (0.0, 0.0))
        else:
            x, y = vector("position", position, 2, -1e6, 1e6)
            radius = in_range("radius", radius, 0.0, 1e6, low_open=True)
            strength = in_range("strength", strength, 0.0, 1.0 / self._params.dt)
            self._brush = ((x, y, radius, strength), vector("velocity", velocity, 2, -1e6, 1e6))
        self._upload_uniforms()

    @property
    def force_field(self) -> np.ndarray | None:
        """Copy of the (H, W, 2) acceleration field, or None."""
        return None if self._force_field is None else self._force_field.copy()

    @property
    def obstacles(self) -> np.ndarray:
        """Copy of the (H, W) boolean obstacle mask."""
        return self._solid.copy()

    # --- sources and sinks --------------------------------------------------------

    def add_source(
        self, position, radius=None, *, size=None, velocity=(0.0, 0.0), colour=(1.0, 1.0, 1.0), rate=None, density=None
    ) -> Emitter:
        """Add a circular (``radius``) or rectangular (``size=(w, h)``) source centred at ``position``.

        Give at most one of ``rate`` (mass per step, spread evenly over its fluid cells)
        or ``density`` (each cell is filled up to this mass every step); with neither, it
        fills to the rest density. Its cells take the source's ``velocity``; colour mixes
        by mass."""
        if rate is not None and density is not None:
            raise fail("rate", rate, "give either rate (mass per step) or density (fill to this mass), not both")
        if rate is None and density is None:
            density = self._params.rest_density
        emitter = Emitter.make("source", position, radius, size, velocity, colour, rate, density)
        return self._add_emitter(emitter)

    def add_sink(self, position, radius=None, *, size=None, rate=None) -> Emitter:
        """Add a circular or rectangular sink: removes ``rate`` mass per step spread over its
        cells (never more than they hold), or everything in them when ``rate`` is None."""
        emitter = Emitter.make("sink", position, radius, size, rate=rate)
        return self._add_emitter(emitter)

    def _add_emitter(self, emitter: Emitter) -> Emitter:
        if not (emitter.covers(self.width, self.height) & ~self._solid).any():
            raise fail(
                "position",
                emitter.position,
                f"the {emitter.kind} covers no fluid cell of the {self.width} x {self.height} grid",
            )
        old = self._read_ledger()
        self._emitters.append(emitter)
        self._emitter_slots = ledger_slots(self._emitters, self.width, self.height)
        first, count = self._emitter_slots[-1]
        ledger = np.zeros(first + count, np.float64)
        ledger[: old.size] = old
        if self._ledger is not None:
            self._ledger.release()
        self._ledger = self.ctx.buffer(ledger.tobytes())
        self._upload_emitters()
        return emitter

    def _upload_emitters(self):
        if self._emitter_buffer is not None:
            self._emitter_buffer.release()
        self._emitter_buffer = self.ctx.buffer(table(self._emitters, self._solid).tobytes())

    @property
    def emitters(self) -> tuple[Emitter, ...]:
        return tuple(self._emitters)

    def _read_ledger(self) -> np.ndarray:
        if self._ledger is None:
            return np.zeros(0, np.float64)
        return np.frombuffer(self._ledger.read(), np.float64)

    def remove_emitter(self, emitter: Emitter) -> None:
        """Stop a source or sink; what it added or removed stays counted."""
        index = next((i for i, e in enumerate(self._emitters) if e is emitter), None)
        if index is None:
            raise fail("emitter", emitter, "not an emitter of this simulation")
        ledger = self._read_ledger()
        first, count = self._emitter_slots[index]
        self._retired[emitter.kind] += float(ledger[first : first + count].sum())
        self._emitters.pop(index)
        self._emitter_slots = ledger_slots(self._emitters, self.width, self.height)
        self._ledger.release()
        kept = np.concatenate([ledger[:first], ledger[first + count :]])
        self._ledger = self.ctx.buffer(kept.tobytes()) if kept.size else None
        if self._emitters:
            self._upload_emitters()

    def paint(self, position, radius: float, *, colour=(1.0, 1.0, 1.0), density=None, velocity=(0.0, 0.0)) -> float:
        """Fill a disc with fluid up to ``density`` (default: the rest density) now; returns the
        mass added, which :meth:`injected_mass` counts."""
        emitter = self.add_source(position, radius, velocity=velocity, colour=colour, density=density)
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
        return -(self._ledger_total("sink") + self._retired["sink"]) + self._removed_by_obstacles

    def diagnostics(self) -> dict[str, float]:
        """Total mass, kinetic energy, momentum, max speed and filled fraction, reduced on the GPU."""
        self._bind_state()
        self._partials.bind_to_storage_buffer(6)
        self._programs["reduce"].run(self._reduce_groups, 1, 1)
        self._barrier()
        rows = np.frombuffer(self._partials.read(), np.float64).reshape(self._reduce_groups, 6)
        sums = rows.sum(axis=0)
        return {
            "step": self.step_count,
            "time": self.time,
            "mass": float(sums[0]),
            "kinetic_energy": float(sums[1]),
            "momentum": (float(sums[2]), float(sums[3])),
            "max_speed": float(rows[:, 4].max()),
            "filled_fraction": float(sums[5]) / (self.width * self.height),
            "injected": self.injected_mass(),
            "removed": self.removed_mass(),
        }

    def total_mass(self) -> float:
        return self.diagnostics()["mass"]

    def kinetic_energy(self) -> float:
        """``sum 1/2 m |v|^2``."""
        return self.diagnostics()["kinetic_energy"]

    def momentum(self) -> tuple[float, float]:
        """``sum m v`` as (x, y)."""
        return self.diagnostics()["momentum"]

    # --- rendering ----------------------------------------------------------------

    def render(
        self, mode: str = "colour", *, origin: str = "lower", colormap: str | None = None, scale: float | None = None
    ) -> np.ndarray:
        """An (H, W, 3) uint8 picture drawn by a shader. Row 0 is the bottom row like every
        array of reflow; ``origin="upper"`` gives image order (row 0 at the top).

        Modes: ``"colour"`` (the dye, opacity by mass); through a colour map, ``"density"``
        (the cell's mass), ``"speed"`` (dimmed where the cell is less than full),
        ``"vorticity"`` (the curl ``dvy/dx - dvx/dy``: ``-scale`` at the bottom of the map,
        0 in the middle, ``+scale`` at the top) and ``"pressure"`` (the equation of state of
        the density that the params' estimator gives now; tension draws as the bottom of the
        map). :mod:`reflow.render.fields` computes the same fields in numpy. Empty cells are
        black, obstacles grey.

        ``colormap`` is one of :data:`reflow.render.colormap.COLORMAP_NAMES` (default: coolwarm
        for vorticity, inferno otherwise); ``scale`` is the value at the top of the map
        (default: :meth:`default_render_scale`)."""
        if origin not in ("lower", "upper"):
            raise fail("origin", origin, "choose 'lower' (row 0 at the bottom) or 'upper' (image order)")
        uniforms = self.shading_uniforms(mode, colormap=colormap, scale=scale)
        render = self._programs["render"]
        for name, value in uniforms.items():
            if name in render:
                render[name].value = value
        if self._pixels is None:
            self._pixels = self.ctx.buffer(reserve=self.width * self.height * 4)
        self._bind_state()
        self._pixels.bind_to_storage_buffer(6)
        render.run(*self._groups)
        self._barrier()
        image = np.frombuffer(self._pixels.read(), np.uint8).reshape(self.height, self.width, 4)[..., :3]
        return np.ascontiguousarray(image[::-1] if origin == "upper" else image)

    def shading_uniforms(
        self, mode: str = "colour", *, colormap: str | None = None, scale: float | None = None
    ) -> dict[str, object]:
        """The uniform values that ``shaders/include/shade.glsl`` needs to colour the cells as
        :meth:`render` does with these arguments (validated the same way)."""
        choice("mode", mode, RENDER_MODES)
        if mode == "colour":
            for name, value in (("colormap", colormap), ("scale", scale)):
                if value is not None:
                    raise fail(name, value, "the 'colour' mode draws the dye and takes no colour map or scale")
            colormap_index, scale = 0, 1.0  # unused by the dye
        else:
            colormap = DEFAULT_COLORMAPS[mode] if colormap is None else choice("colormap", colormap, COLORMAP_NAMES)
            scale = (
                self.default_render_scale(mode) if scale is None else in_range("scale", scale, 0.0, 1e30, low_open=True)
            )
            colormap_index = COLORMAP_NAMES.index(colormap)
        p = self._params
        return {
            "grid_size": (self.width, self.height),
            "mode": RENDER_MODES.index(mode),
            "colormap_index": colormap_index,
            "scale": scale,
            "rest_density": p.rest_density,
            "stiffness": p.stiffness,
            "exponent": p.exponent,
            "kernel_radius": p.kernel_radius,
        }

    def default_render_scale(self, mode: str) -> float:
        """The value :meth:`render` puts at the top of the map unless told: twice the rest density
        (density), ``max_speed`` (speed), ``max_speed / 8``, a difference of ``max_speed`` over 8
        cells (vorticity), and the pressure at twice the rest density (pressure)."""
        choice("mode", mode, tuple(DEFAULT_COLORMAPS))
        p = self._params
        if mode == "density":
            return 2.0 * p.rest_density
        if mode == "speed":
            return p.max_speed
        if mode == "vorticity":
            return p.max_speed / 8.0
        pressure = float(reference.equation_of_state(2.0 * p.rest_density, p))
        return pressure if pressure > 0.0 else 1.0  # stiffness 0: every pressure is 0, any scale draws it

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
            "removed_by_obstacles": self._removed_by_obstacles,
            "retired": dict(self._retired),
        }

    @classmethod
    def from_snapshot(cls, snapshot: dict, *, ctx: moderngl.Context | None = None) -> Simulation:
        """The simulation of a :meth:`snapshot`: stepping it gives bit for bit what the original would."""
        height, width = snapshot["solid"].shape
        sim = cls(width, height, Params(**snapshot["params"]), ctx=ctx)
        sim._solid = snapshot["solid"].astype(bool)
        if sim._params.storage == "fp32":
            sim._solid_buffer.write(sim._solid.astype(np.uint32).tobytes())
        sim._write_raw(snapshot["motion"], snapshot["matter"])
        if snapshot["force_field"] is not None:
            sim.set_force_field(snapshot["force_field"])
        if snapshot["emitters"]:
            sim._emitters = [Emitter.make(**e) for e in snapshot["emitters"]]
            sim._emitter_slots = ledger_slots(sim._emitters, width, height)
            sim._ledger = sim.ctx.buffer(np.ascontiguousarray(snapshot["ledger"], np.float64).tobytes())
            sim._upload_emitters()
        sim.step_count = int(snapshot["step_count"])
        sim.time = float(snapshot["time"])
        sim._removed_by_obstacles = float(snapshot["removed_by_obstacles"])
        sim._retired = {kind: float(value) for kind, value in snapshot["retired"].items()}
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
        """Free the GPU buffers now rather than when the object is collected."""
        for buffer in (
            self._force_buffer,
            *self._motion,
            *self._matter,
            self._solid_buffer,
            self._density,
            self._partials,
            self._emitter_buffer,
            self._ledger,
            self._pixels,
        ):
            if buffer is not None:
                buffer.release()

    def __repr__(self) -> str:
        return f"Simulation({self.width}, {self.height}, step={self.step_count}, params={self._params})"
