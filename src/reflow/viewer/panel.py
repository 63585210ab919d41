"""The viewer's live panel: Dear ImGui through imgui-bundle.

It is drawn by imgui-bundle's own GLFW backend (``imgui_bundle.python_backends``, which
renders with PyOpenGL into the same OpenGL context as moderngl and saves and restores the
state it touches). That backend is kept in step with the bindings by their author; the
moderngl-window integration, the other choice, still uses the font-atlas calls that
Dear ImGui 1.92 removed.

The change handlers (:meth:`Panel.apply`, :meth:`Panel.apply_emitter`) are plain methods: a
widget that changes calls them, and so can a test. An invalid value never raises: the
simulation keeps its previous value and :attr:`Panel.error` says why; a value that is taken
with a warning (a stiffness whose sound outruns the step) shows it in :attr:`Panel.warning`.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

from ..render.camera import MAX_ELEVATION, MAX_ZOOM, Camera
from ..render.colormap import COLORMAP_NAMES
from ..render.shading import SLICE_AXES
from ..sim.checks import in_range
from ..sim.emitters import Emitter
from ..sim.params import (
    DENSITY_ESTIMATORS,
    EQUATIONS_OF_STATE,
    MAX_DIFFUSION_RADIUS,
    MAX_MAGNITUDE,
    MIN_DIFFUSION_RADIUS,
)
from .controls import KEY_HELP, MIN_ZOOM, MOUSE_HELP, STEP_LADDER

WIDTH = 340  # screen units, times the window's ui_scale
HEIGHT = 560  # a first window is at least this tall when the panel shows
#: The continuous parameters the panel changes: (name, slider minimum, maximum, format). Ctrl+click on
#: a slider types any value; out-of-range values are refused with the reason.
PARAM_SLIDERS = (
    ("dt", 0.05, 2.0, "%.3f"),
    ("viscosity", 0.0, 0.25, "%.4f"),
    ("stiffness", 0.0, 2.0, "%.3f"),
    ("exponent", 1.0, 7.0, "%.2f"),
    ("rest_density", 0.1, 4.0, "%.3f"),
    ("diffusion_radius", MIN_DIFFUSION_RADIUS, MAX_DIFFUSION_RADIUS, "%.3f"),
)
GRAVITY_RANGE = 0.05
DROP_CHOICES = ("fluid", "obstacles")


class Panel:
    """The panel of a viewer (any ``host`` with a ``sim``; the viewer's other settings are read
    and set on it by :meth:`draw`)."""

    def __init__(self, host):
        self.host = host
        self.error: str | None = None  # the last refused change
        self.warning: str | None = None  # what the last parameter change was warned of
        self.visible = True
        self.help_visible = False
        self._slots: list = []  # the simulation's emitters in a stable order: an edited one keeps its place

    # --- change handlers -------------------------------------------------------------

    def taken(self, change) -> bool:
        """Run ``change()``: False (and :attr:`error` set) if refused; what it is warned of goes to
        :attr:`warning`, not to the terminal (a slider would say it once a value)."""
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                change()
        except (ValueError, TypeError) as error:
            self.error = str(error)
            return False
        self.error = None
        self.warning = str(caught[-1].message) if caught else None
        return True

    def apply(self, **changes) -> bool:
        """``sim.set_params(**changes)``; False (and :attr:`error` set) if refused."""
        return self.taken(lambda: self.host.sim.set_params(**changes))

    def emitters(self) -> list:
        """The simulation's sources and sinks in the panel's order."""
        current = self.host.sim.emitters
        if {id(e) for e in self._slots} != {id(e) for e in current}:
            self._slots = list(current)
        return list(self._slots)

    def apply_emitter(self, index: int, **changes) -> bool:
        """Replace emitter ``index`` (of :meth:`emitters`) by one with ``changes`` (any of
        ``velocity``, ``colour``, ``rate``, ``density``); what the old one added stays counted."""
        sim = self.host.sim
        old = self.emitters()[index]
        spec = {**dataclasses.asdict(old), **changes}
        where = (spec["position"], spec["radius"])

        def replace():  # in the old one's place in the order the emitters act in
            if old.kind == "source":
                keep = (spec[k] for k in ("size", "velocity", "colour", "rate", "density"))
                new = Emitter.source(*where, *keep, sim.params)
            else:
                new = Emitter.make("sink", *where, spec["size"], rate=spec["rate"], dims=sim.dimensions)
            self._slots[index] = sim._replace_emitter(old, new)

        return self.taken(replace)

    # --- drawing ---------------------------------------------------------------------

    def draw(self, scale: float = 1.0) -> None:
        """Lay out this frame's widgets (between ``imgui.new_frame()`` and ``imgui.render()``)."""
        from imgui_bundle import imgui

        if self.help_visible:
            self._draw_help(imgui)
        if not self.visible:
            return
        io = imgui.get_io()
        width = WIDTH * scale
        imgui.set_next_window_pos((io.display_size.x - width, 0.0))
        imgui.set_next_window_size((width, io.display_size.y))
        flags = (
            imgui.WindowFlags_.no_move
            | imgui.WindowFlags_.no_resize
            | imgui.WindowFlags_.no_collapse
            | imgui.WindowFlags_.no_saved_settings
        )
        imgui.begin("reflow", None, flags)
        imgui.push_item_width(-150.0 * scale)
        self._draw_run(imgui)
        self._draw_stats(imgui)
        if imgui.collapsing_header("Parameters", imgui.TreeNodeFlags_.default_open):
            self._draw_params(imgui)
        if imgui.collapsing_header("Sources and sinks", imgui.TreeNodeFlags_.default_open):
            self._draw_emitters(imgui)
        if self.host.sim.dimensions == 2 and imgui.collapsing_header(
            "Brush and paint", imgui.TreeNodeFlags_.default_open
        ):
            self._draw_brush(imgui)
        if self.host.sim.dimensions == 3 and imgui.collapsing_header("3D view", imgui.TreeNodeFlags_.default_open):
            self._draw_3d_view(imgui)
        if imgui.collapsing_header("View"):
            self._draw_view(imgui)
        if imgui.collapsing_header("Keys and mouse"):
            self._draw_key_list(imgui)
        imgui.pop_item_width()
        imgui.end()

    def _draw_run(self, imgui) -> None:
        host = self.host
        if imgui.button("Resume" if not host.running else "Pause"):
            host.command("pause")
        imgui.same_line()
        if imgui.button("Step"):
            host.command("step")
        imgui.same_line()
        if imgui.button("Reset"):
            host.command("reset")
        imgui.same_line()
        if imgui.button("Screenshot"):
            host.command("screenshot")
        most = STEP_LADDER[-1]
        changed, steps = imgui.slider_int("steps / frame", host.steps_per_frame, 1, most)
        if changed:
            host.steps_per_frame = min(
                max(1, int(steps)), most
            )  # Ctrl+click types past the slider: a frame could take minutes
        changed, _ = imgui.checkbox(f"checkpoints every {host.checkpoint_every} steps", host.checkpointing)
        if changed:
            host.command("checkpoints")
        if host.recording:
            imgui.text_colored((1.0, 0.35, 0.3, 1.0), f"recording {host.record_path} ({host.recorded_frames} frames)")
        if self.error:
            imgui.text_colored((1.0, 0.45, 0.35, 1.0), "refused:")
            imgui.text_wrapped(self.error)
        elif self.warning:
            imgui.text_colored((1.0, 0.8, 0.3, 1.0), "warning:")
            imgui.text_wrapped(self.warning)
        elif host.status:
            imgui.text_wrapped(host.status)

    def _draw_stats(self, imgui) -> None:
        host, sim = self.host, self.host.sim
        imgui.separator()
        sides = " x ".join(map(str, sim.grid_size))
        imgui.text(f"{sides} cells, step {sim.step_count}, t = {sim.time:.1f}")
        imgui.text(f"{host.fps:6.1f} frames/s, {host.fps * (host.steps_per_frame if host.running else 0):7.0f} steps/s")
        if host.pass_ms:
            total = sum(host.pass_ms.values())
            parts = ", ".join(f"{name} {ms:.2f}" for name, ms in host.pass_ms.items())
            imgui.text_wrapped(f"GPU ms a step: {total:.2f} ({parts})")
        d = host.stats
        if d:
            imgui.text(f"mass {d['mass']:.6g}, filled {100.0 * d['filled_fraction']:.1f} percent")
            imgui.text(f"injected {d['injected']:.6g}, removed {d['removed']:.6g}")
            imgui.text(f"max speed {d['max_speed']:.3g}, kinetic energy {d['kinetic_energy']:.4g}")
        imgui.separator()

    def _draw_params(self, imgui) -> None:
        p = self.host.sim.params
        for name, low, high, fmt in PARAM_SLIDERS:
            changed, value = imgui.slider_float(name, float(getattr(p, name)), low, high, fmt)
            if changed:
                self.apply(**{name: float(value)})
        slider = imgui.slider_float3 if len(p.gravity) == 3 else imgui.slider_float2
        changed, gravity = slider("gravity", list(p.gravity), -GRAVITY_RANGE, GRAVITY_RANGE, "%.4f")
        if changed:
            self.apply(gravity=tuple(float(g) for g in gravity))
        changed, index = imgui.combo(
            "equation of state", EQUATIONS_OF_STATE.index(p.equation_of_state), list(EQUATIONS_OF_STATE)
        )
        if changed:
            self.apply(equation_of_state=EQUATIONS_OF_STATE[index])
        changed, index = imgui.combo("density", DENSITY_ESTIMATORS.index(p.density_estimator), list(DENSITY_ESTIMATORS))
        if changed:
            self.apply(density_estimator=DENSITY_ESTIMATORS[index])
        changed, radius = imgui.slider_int("stencil radius", p.stencil_radius, 1, 2)
        if changed:
            self.apply(stencil_radius=int(radius))
        imgui.push_style_color(imgui.Col_.text, imgui.get_style_color_vec4(imgui.Col_.text_disabled))
        imgui.text_wrapped(f"max speed {p.max_speed:.3g} (follows dt and the diffusion radius)")
        imgui.pop_style_color()

    def _draw_emitters(self, imgui) -> None:
        emitters = self.emitters()
        if not emitters:
            imgui.text_disabled("none in this scene (Shift + left drag paints fluid)")
        for index, e in enumerate(emitters):
            imgui.push_id(index)
            at = ", ".join(f"{c:.0f}" for c in e.position)
            imgui.text(f"{e.kind} {index + 1} at ({at})")
            if e.kind == "source":
                changed, colour = imgui.color_edit3("colour", list(e.colour))
                if changed:
                    self.apply_emitter(index, colour=tuple(float(c) for c in colour))
                slider = imgui.slider_float3 if len(e.velocity) == 3 else imgui.slider_float2
                changed, velocity = slider("velocity", list(e.velocity), -1.0, 1.0, "%.3f")
                if changed:
                    self.apply_emitter(index, velocity=tuple(float(v) for v in velocity))
                if e.rate is not None:
                    changed, rate = imgui.slider_float("rate (mass/step)", e.rate, 0.01, 20.0, "%.3f")
                    if changed:
                        self.apply_emitter(index, rate=float(rate))
                else:
                    changed, density = imgui.slider_float("fill density", e.density, 0.01, 4.0, "%.3f")
                    if changed:
                        self.apply_emitter(index, density=float(density))
            else:
                if e.rate is not None:
                    changed, rate = imgui.slider_float("rate (mass/step)", e.rate, 0.01, 20.0, "%.3f")
                    if changed:
                        self.apply_emitter(index, rate=float(rate))
                else:
                    imgui.text_disabled("drains everything it covers")
            imgui.pop_id()

    def _draw_brush(self, imgui) -> None:
        host = self.host
        largest = max(host.sim.width, host.sim.height) / 2.0
        changed, radius = imgui.slider_float("brush radius", host.brush_radius, 1.0, largest, "%.1f cells")
        if changed:
            host.brush_radius = min(max(float(radius), 1.0), largest)
        changed, strength = imgui.slider_float("push strength", host.brush_strength, 0.01, 1.0, "%.2f")
        if changed:
            host.brush_strength = min(max(float(strength), 0.0), 1.0 / host.sim.params.dt)
        changed, colour = imgui.color_edit3("paint colour", list(host.paint_colour))
        if changed:
            host.paint_colour = tuple(min(max(float(c), 0.0), 1.0) for c in colour)
        changed, density = imgui.slider_float("paint density", host.paint_density, 0.05, 4.0, "%.2f")
        if changed:
            try:  # as paint() would refuse it, at every stroke
                host.paint_density = in_range("paint density", density, 0.0, MAX_MAGNITUDE, low_open=True)
                self.error = None
            except ValueError as error:
                self.error = str(error)
        imgui.text("dropped images become")
        for index, name in enumerate(DROP_CHOICES):
            imgui.same_line()
            if imgui.radio_button(name, host.drop_as == name):
                host.drop_as = name

    def _draw_view(self, imgui) -> None:
        host = self.host
        modes = host.modes
        changed, index = imgui.combo("mode (V)", modes.index(host.mode), list(modes))
        if changed:
            host.mode = modes[index]
            host.colormap = host.scale = None
        if host.mode == "colour":
            return
        current = host.colormap or "(default)"
        names = ["(default)", *COLORMAP_NAMES]
        changed, index = imgui.combo("colour map", names.index(current), names)
        if changed:
            host.colormap = None if index == 0 else names[index]
        auto = host.scale is None
        changed, auto = imgui.checkbox("automatic scale", auto)
        if changed:
            host.scale = None if auto else host.sim.default_render_scale(host.mode)
        if host.scale is not None:
            top = 4.0 * host.sim.default_render_scale(host.mode)
            changed, value = imgui.slider_float("scale", host.scale, top / 400.0, top, "%.4g")
            if changed and 0 < value < math.inf:
                host.scale, self.error = float(value), None
            elif changed:
                self.error = f"scale = {value} is not allowed: expected a finite number > 0"

    def _draw_3d_view(self, imgui) -> None:
        host = self.host
        changed, on = imgui.checkbox("slice view (X)", host.slice_view)
        if changed:
            host.set_slice_view(on)
        if host.slice_view:
            imgui.text("axis (A)")
            for axis in SLICE_AXES:
                imgui.same_line()
                if imgui.radio_button(axis, host.slice_axis == axis) and axis != host.slice_axis:
                    host.slice_axis = axis
                    host.move_slice(0)
            cells = host.sim.grid_size[SLICE_AXES.index(host.slice_axis)]
            changed, index = imgui.slider_int("slice ([ ])", host.slice_index, 0, cells - 1)
            if changed:
                host.move_slice(index - host.slice_index)
            return
        camera = host.camera
        # Ctrl+click types any value: clamped to what a Camera allows
        changed, azimuth = imgui.slider_float("azimuth", camera.azimuth, -180.0, 180.0, "%.0f deg")
        if changed and math.isfinite(azimuth):
            camera = camera.replace(azimuth=(float(azimuth) + 180.0) % 360.0 - 180.0)
            self.error = None
        elif changed:
            self.error = f"azimuth = {azimuth} is not allowed: expected a finite number of degrees"
        changed, elevation = imgui.slider_float(
            "elevation", camera.elevation, -MAX_ELEVATION, MAX_ELEVATION, "%.0f deg"
        )
        if changed:
            camera = camera.replace(elevation=min(max(float(elevation), -MAX_ELEVATION), MAX_ELEVATION))
        changed, zoom = imgui.slider_float("zoom", camera.zoom, MIN_ZOOM, 10.0, "%.2f")
        if changed:
            camera = camera.replace(zoom=min(max(float(zoom), MIN_ZOOM), MAX_ZOOM))
        if imgui.button("Reset camera"):
            camera = Camera()
        host.camera = camera

    def _draw_key_list(self, imgui) -> None:
        for keys, what in (*KEY_HELP, *MOUSE_HELP):
            imgui.text(f"{keys:>18}  {what}")

    def _draw_help(self, imgui) -> None:
        io = imgui.get_io()
        imgui.set_next_window_pos((io.display_size.x * 0.5, io.display_size.y * 0.5), 0, (0.5, 0.5))
        flags = imgui.WindowFlags_.always_auto_resize | imgui.WindowFlags_.no_saved_settings
        _, keep = imgui.begin("Keys and mouse (H)", True, flags)
        self._draw_key_list(imgui)
        imgui.end()
        if keep is False:
            self.help_visible = False
