"""The interactive viewer: a window that steps a simulation and draws it from the GPU.

Each frame: apply the mouse tool, step, draw the state with ``view_fragment.glsl`` straight
from the state buffers (a full-screen triangle; nothing is read back), draw the panel, and
read the frame back only to record it or to save a screenshot. Every input goes through
the ``on_*`` handlers, whether from GLFW's callbacks or from a test's script.

A 3D simulation shows as its ray-marched view from an orbit camera (left drag orbits, scroll
zooms) or as a slice (X toggles, A changes its axis, [ and ] or scroll move it); the mouse
tools (push, paint, obstacles) and dropped images are for 2D grids.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Self

import moderngl
import numpy as np

from ..gpu.shaders import draw_program, forget, set_uniforms
from ..io.atomic import unwritable_folder
from ..io.images import load_fluid, load_image, obstacle_mask
from ..io.video import letterbox
from ..render import shading
from ..render.camera import Camera
from ..render.shading import RENDER_MODES, SLICE_AXES, VOLUME_MODES
from ..scene import Scene, build, resolve
from ..scene.build import grid_size_of
from ..scene.schema import Outputs, SceneError, VideoOutput
from ..sim.checks import fail, integer
from ..sim.simulation import Simulation
from . import controls
from .controls import Rect
from .panel import HEIGHT as PANEL_HEIGHT
from .panel import WIDTH as PANEL_WIDTH
from .panel import Panel
from .window import Window, open_window

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".gif", ".bmp", ".tif", ".tiff", ".webp")
GRID_MODES = ("fixed", "window")
DEFAULT_IMAGE_WIDTH = 256  # cells across an image's grid
BACKGROUND = (0.09, 0.09, 0.11)  # around the grid (letterboxing)
DIAGNOSTICS_EVERY = 0.25  # seconds between diagnostics (a GPU reduction and a small read-back)
TIMING_EVERY = 0.5  # seconds between timed steps (GL timer queries around each pass)
FPS_EVERY = 0.5  # seconds over which the frame rate is counted
REBUILD_DELAY = 0.3  # seconds a new window size must hold before --grid window rebuilds
DEFAULT_SCREEN = (1280, 800)
VOLUME_ASPECT = (4, 3)  # the first window's picture in 3D, in place of the grid's sides
NO_CURSOR = (0.0, 0.0, 1.0, 0.0)

#: A test's script: called with the viewer, it yields between frames (``yield`` runs one frame,
#: ``yield n`` runs n) and calls the ``on_*`` handlers in between; the viewer closes when it returns.
Script = Callable[["Viewer"], Iterator[int | None]]


def is_image(source: str | os.PathLike | None) -> bool:
    return source is not None and Path(source).suffix.lower() in IMAGE_SUFFIXES and Path(source).is_file()


def scene_for(source, *, size=None, width: int | None = None, obstacles: bool = False) -> Scene:
    """The scene that ``reflow view SOURCE`` shows: a scene file, a built-in scene's name, or an
    image (its pixels become fluid, or with ``obstacles`` its dark pixels obstacles in a jet),
    ``width`` cells wide (default 256) unless ``size`` is given."""
    if source is None:
        source = "two-sources"
    if is_image(source):
        from ..scene.pictures import fluid_picture_scene, obstacle_picture_scene, picture_grid

        if size is not None and width is not None:
            raise fail("width", width, "the size gives the grid, and the width one of its sides: give one or the other")
        if size is not None and len(size) != 2:
            raise fail(
                "size", "x".join(map(str, size)), f"an image {str(source)!r} makes a 2D scene: give WIDTHxHEIGHT"
            )
        w, h = size or picture_grid(source, width or DEFAULT_IMAGE_WIDTH)
        return (obstacle_picture_scene if obstacles else fluid_picture_scene)(source, w, h)
    if obstacles:
        raise ValueError(f"obstacles = True is not allowed with {str(source)!r}: --obstacles is for an image")
    if width is not None:
        raise ValueError(f"width = {width!r} is not allowed with {str(source)!r}: --width is for an image; use --size")
    return resolve(source)


class Viewer:
    """The interactive viewer of a scene (see :func:`scene_for` for ``source``), or of the simulation
    that ``simulation(ctx)`` builds on the window's OpenGL context (called again on reset; e.g. a 3D
    :class:`~reflow.Simulation` set up by hand).

    ``grid="fixed"`` keeps the scene's grid (``size`` overrides it) and scales it into the
    window, letterboxed; ``grid="window"`` makes the grid follow the window at
    ``pixels_per_cell`` and rebuilds the scene when the window's size changes. ``record``
    writes every frame, as the window shows it, to a video (``.mp4``/``.gif``/``folder/``).
    ``script`` drives the viewer from a test (see :data:`Script`); ``visible=False`` hides the
    window.

    Use as a context manager, or call :meth:`close`; :meth:`run` runs the loop.
    """

    def __init__(
        self,
        source=None,
        *,
        simulation: Callable[[moderngl.Context], Simulation] | None = None,
        size: tuple[int, int] | None = None,
        width: int | None = None,
        obstacles: bool = False,
        grid: str = "fixed",
        pixels_per_cell: int = 3,
        window_size: tuple[int, int] | None = None,
        steps_per_frame: int = 4,
        vsync: bool = False,
        record: str | os.PathLike | None = None,
        record_fps: float = 30.0,
        panel: bool = True,
        screenshots: str | os.PathLike = ".",
        checkpoints: str | os.PathLike = "checkpoints",
        checkpoint_every: int = 1000,
        script: Script | None = None,
        visible: bool = True,
        quiet: bool = False,
    ):
        if grid not in GRID_MODES:
            raise ValueError(f"grid = {grid!r} is not allowed: choose 'fixed' or 'window'")
        pixels_per_cell = integer("pixels_per_cell", pixels_per_cell, 1, 1 << 16)
        steps_per_frame = integer("steps_per_frame", steps_per_frame, 1, 1 << 30)
        checkpoint_every = integer("checkpoint_every", checkpoint_every, 1, 1 << 62)
        if simulation is not None and (source is not None or grid != "fixed"):
            raise ValueError(
                "simulation = a function is not allowed with a source or grid = 'window': it builds the simulation"
            )
        self._make_simulation = simulation
        self.scene = None if simulation is not None else scene_for(source, size=size, width=width, obstacles=obstacles)
        self.grid_mode = grid
        self.pixels_per_cell = int(pixels_per_cell)
        self.steps_per_frame = int(steps_per_frame)
        self.screenshots = Path(screenshots)
        self.checkpoint_folder = Path(checkpoints)
        for name, folder in (("screenshots", self.screenshots), ("checkpoints", self.checkpoint_folder)):
            if folder.exists() and not folder.is_dir():  # said now, not when S or C is pressed
                raise ValueError(f"{name} = {str(folder)!r} is not allowed: it is a file; give a folder")
            if problem := unwritable_folder(folder):
                raise ValueError(f"{name} = {str(folder)!r} is not allowed: {problem}")
        self.checkpoint_every = int(checkpoint_every)
        self.quiet = quiet
        self._script = script
        self.record_path = None if record is None else Path(record)
        if record is not None:
            from ..io.video import FrameWriter

            recorder = FrameWriter(record, fps=record_fps, name="record")  # checks the path before a window opens
            if self.scene is not None:  # and that the recording writes over none of the scene's files
                recording = Outputs(video=VideoOutput(str(record)))
                dataclasses.replace(self.scene, outputs=recording).check_output_paths()

        # what the panel and the keys change
        self.running = True
        self.mode = "colour"
        self.colormap: str | None = None
        self.scale: float | None = None
        self.brush_radius = 6.0
        self.brush_strength = 0.3
        self.paint_colour = (0.95, 0.55, 0.15)
        self.paint_density = 1.0  # the simulation's rest mass once it is built
        self.drop_as = "fluid"
        self.camera = Camera()  # 3D: the ray-marched view's
        self.slice_view = False  # 3D: a slice rather than the ray-marched view
        self.slice_axis = "z"
        self.slice_index = 0  # the middle of the grid once it is built
        self.checkpointing = False
        self.status = ""

        # what the viewer reports
        self.frames = 0
        self.fps = 0.0
        self.pass_ms: dict[str, float] = {}
        self.stats: dict | None = None
        self.painted_mass = 0.0  # mass added by painting, as sim.paint reported it
        self.last_screenshot: Path | None = None
        self.last_frame: np.ndarray | None = None  # the last frame read back (screenshot or recording), image order
        self.recorded_frames = 0

        # input state
        self._cursor: tuple[float, float] | None = None  # window coordinates
        self._shift = False
        self._tool: str | None = None
        self._tool_button: int | None = None
        self._last_point: tuple[float, float] | None = None  # grid coordinates at the previous frame
        self._drag_velocity = (0.0, 0.0)
        self._orbit_from: tuple[float, float] | None = None  # 3D: the cursor where the orbiting drag was last
        self._single_step = False
        self._screenshot_due = False
        self._quit = False

        self.panel = Panel(self)
        self.panel.visible = panel
        grid_size = None if self.scene is None else grid_size_of(self.scene, size)
        flat_scene = self.scene is not None and self.scene.dimensions == 2
        picture = grid_size if flat_scene else VOLUME_ASPECT  # what the first window is shaped for
        self._closed = False
        self.window: Window | None = None
        self._writer = None
        self.sim: Simulation | None = None
        if grid == "window" and flat_scene and size is not None:
            raise fail(
                "size", "x".join(map(str, size)), "grid = 'window' sizes the grid by the window; give one or the other"
            )
        try:
            self._open_window(window_size, picture, vsync=vsync, visible=visible, panel=panel)
            self.ctx: moderngl.Context = self.window.ctx
            self.sim = self._build_in_window() if grid == "window" and flat_scene else self._build(grid_size)
            self.paint_density = self.sim.params.rest_mass
            self.slice_index = self.sim.grid_size[-1] // 2
            self._start_gui()
            self._connect_callbacks()
            if record is not None:
                self._writer = recorder.__enter__()
            self._record_size: tuple[int, int] | None = None
        except BaseException:
            self.close()
            raise
        self._pending_size: tuple[tuple[int, int], float] | None = None
        self._fps_since, self._fps_frames = time.perf_counter(), 0
        self._last_diagnostics = -1e9
        self._last_timing = -1e9
        self._last_checkpoint_step = self.sim.step_count
        self._checkpoints = None  # the CheckpointSeries of this simulation, from its first checkpoint
        self._vaos: dict[int, moderngl.VertexArray] = {}

    # --- set-up ------------------------------------------------------------------------

    def _open_window(self, window_size, picture, *, vsync: bool, visible: bool, panel: bool) -> None:
        """The window: ``window_size``, or sized for a picture of the ``picture`` aspect (and the
        panel) on the screen, shown once it has its size."""
        self.window = open_window(
            window_size or (1, 1), self._title(), vsync=vsync, visible=False if window_size is None else visible
        )
        if window_size is None:
            screen = self._screen_size() or DEFAULT_SCREEN
            scale = self.window.ui_scale
            first = controls.window_size_for(
                picture, screen, int(PANEL_WIDTH * scale) if panel else 0, int(PANEL_HEIGHT * scale) if panel else 0
            )
            self.window.glfw.set_window_size(self.window.handle, *first)
            if visible:
                self.window.glfw.show_window(self.window.handle)

    def _build_in_window(self) -> Simulation:
        """The 2D scene on the grid that the window's view area gives at ``pixels_per_cell``
        (``grid="window"``; a 3D grid keeps its size: the window shows a picture of it)."""
        area = self._view_area()
        grid_size = controls.grid_for_area(area, self.pixels_per_cell)
        try:
            return self._build(grid_size)
        except SceneError as error:
            raise SceneError(
                f"grid = 'window': the window's {area.width:g} x {area.height:g} pixels beside the panel, at "
                f"{self.pixels_per_cell:g} pixels a cell, give a {grid_size[0]} x {grid_size[1]} grid, "
                f"which the scene does not fit ({error}); open a larger window or take fewer pixels a cell"
            ) from None

    @property
    def name(self) -> str:
        """The scene's short name (a file's stem)."""
        if self.scene is None:
            return "simulation"
        return Path(self.scene.name).stem or "scene"

    def _build(self, size: tuple[int, ...] | None, params=None) -> Simulation:
        """A new simulation: the scene's at ``size``, or ``simulation(ctx)``'s; with ``params`` if given."""
        if self.scene is None:
            sim = self._make_simulation(self.ctx)
            if params is not None:
                sim.set_params(params)
            return sim
        scene = self.scene if params is None else dataclasses.replace(self.scene, params=params)
        return build(scene, size=size, ctx=self.ctx)

    @property
    def three_d(self) -> bool:
        return self.sim.dimensions == 3

    @property
    def flat(self) -> bool:
        """Whether the window shows a flat picture, one cell a pixel: the 2D grid or a slice."""
        return not self.three_d or self.slice_view

    @property
    def modes(self) -> tuple[str, ...]:
        """The render modes of what the window shows (the ray-marched view draws no vorticity)."""
        return RENDER_MODES if self.flat else VOLUME_MODES

    def _title(self) -> str:
        return f"reflow: {self.name}"

    def _screen_size(self) -> tuple[int, int] | None:
        glfw = self.window.glfw
        monitor = glfw.get_primary_monitor()
        mode = glfw.get_video_mode(monitor) if monitor else None
        return (mode.size.width, mode.size.height) if mode else None

    def _start_gui(self) -> None:
        if self.window.egl and "OpenGL" not in sys.modules:
            os.environ.setdefault("PYOPENGL_PLATFORM", "egl")  # PyOpenGL must use the context's API
        elif sys.platform.startswith("linux") and "OpenGL" not in sys.modules:
            os.environ.setdefault("PYOPENGL_PLATFORM", "glx")
        try:
            from imgui_bundle import imgui
            from imgui_bundle.python_backends.glfw_backend import GlfwRenderer
        except ImportError as error:
            from .window import INSTALL, ViewerUnavailableError

            raise ViewerUnavailableError(f"{INSTALL} ({error})") from None
        self._imgui = imgui
        self._gui_context = imgui.create_context()
        io = imgui.get_io()
        io.set_ini_filename(None)  # no imgui.ini in the working folder
        scale = self.window.ui_scale
        if scale != 1.0:
            imgui.get_style().scale_all_sizes(scale)
            imgui.get_style().font_scale_dpi = scale
        self._gui = GlfwRenderer(self.window.handle, attach_callbacks=False)

    def _connect_callbacks(self) -> None:
        glfw, handle = self.window.glfw, self.window.handle
        glfw.set_key_callback(handle, lambda _, key, scancode, action, mods: self.on_key(key, scancode, action, mods))
        glfw.set_char_callback(handle, lambda _, codepoint: self.on_char(codepoint))
        glfw.set_cursor_pos_callback(handle, lambda _, x, y: self.on_cursor_pos(x, y))
        glfw.set_mouse_button_callback(
            handle, lambda _, button, action, mods: self.on_mouse_button(button, action, mods)
        )
        glfw.set_scroll_callback(handle, lambda _, dx, dy: self.on_scroll(dx, dy))
        glfw.set_drop_callback(handle, lambda _, paths: self.on_drop(paths))

    # --- where things are --------------------------------------------------------------

    def _panel_pixels(self) -> float:
        """The panel's width in framebuffer pixels (0 when hidden)."""
        if not self.panel.visible:
            return 0.0
        window_w, fb_w = self.window.size[0], self.window.framebuffer_size[0]
        return PANEL_WIDTH * self.window.ui_scale * fb_w / max(window_w, 1)

    def _view_area(self) -> Rect:
        return controls.view_area(self.window.framebuffer_size, self._panel_pixels())

    def picture_size(self) -> tuple[int, int]:
        """The flat picture's (width, height) in cells: the grid's, or the slice's."""
        if self.three_d:
            return shading.slice_size(self.sim.grid_size, self.slice_axis)
        return (self.sim.width, self.sim.height)

    def viewport(self) -> Rect:
        """Where the picture is drawn, in framebuffer pixels: the grid or the slice letterboxed, the
        ray-marched view over the whole area left of the panel."""
        if not self.flat:
            return self._view_area()
        return controls.fit(self.picture_size(), self._view_area())

    def grid_point(self, position: tuple[float, float]) -> tuple[float, float]:
        """A window position in grid coordinates."""
        w = self.window
        return controls.window_to_grid(
            position, w.size, w.framebuffer_size, self.viewport(), (self.sim.width, self.sim.height)
        )

    def window_point(self, point: tuple[float, float]) -> tuple[float, float]:
        """A grid point in window coordinates (where a script puts the cursor)."""
        w = self.window
        return controls.grid_to_window(
            point, w.size, w.framebuffer_size, self.viewport(), (self.sim.width, self.sim.height)
        )

    # --- input: what GLFW's callbacks call ---------------------------------------------

    def _gui_wants_mouse(self) -> bool:
        return bool(self._imgui.get_io().want_capture_mouse)

    def on_key(self, key: int, scancode: int, action: int, mods: int) -> None:
        self._gui.keyboard_callback(self.window.handle, key, scancode, action, mods)
        self._shift = controls.shift_held(self._shift, key, action)
        if self._imgui.get_io().want_capture_keyboard:  # typing in a field (Esc cancels the edit)
            return
        command = controls.command_for_key(key, action)
        if command:
            self.command(command)

    def on_char(self, codepoint: int) -> None:
        self._imgui.get_io().add_input_character(codepoint)
        if self._imgui.get_io().want_text_input:
            return
        command = controls.command_for_char(codepoint)
        if command:
            self.command(command)

    def on_cursor_pos(self, x: float, y: float) -> None:
        self._imgui.get_io().add_mouse_pos_event(x, y)
        self._cursor = (x, y)
        if self._orbit_from is not None:
            self.camera = controls.orbit(self.camera, x - self._orbit_from[0], y - self._orbit_from[1])
            self._orbit_from = (x, y)

    def on_mouse_button(self, button: int, action: int, mods: int) -> None:
        self._imgui.get_io().add_mouse_button_event(button, action == controls.PRESS)
        if action == controls.PRESS:
            if self._tool is not None or self._orbit_from is not None or self._gui_wants_mouse():
                return
            if self.three_d:
                if button == controls.MOUSE_LEFT and not self.slice_view and self._cursor is not None:
                    self._orbit_from = self._cursor
                return
            self._tool = controls.tool_for_button(button, mods)
            self._tool_button = button
            self._last_point = None
            self._drag_velocity = (0.0, 0.0)
        elif action == controls.RELEASE and button == controls.MOUSE_LEFT:
            self._orbit_from = None
        if action == controls.RELEASE and button == self._tool_button:
            self._end_tool()

    def on_scroll(self, dx: float, dy: float) -> None:
        self._imgui.get_io().add_mouse_wheel_event(dx, dy)
        if self._gui_wants_mouse():
            return
        if self.three_d and self.slice_view:
            self.move_slice(dy)
        elif self.three_d:
            self.camera = controls.zoom(self.camera, dy)
        else:
            largest = max(self.sim.width, self.sim.height) / 2.0
            self.brush_radius = controls.scroll_radius(self.brush_radius, dy, largest)

    def on_drop(self, paths: list[str]) -> None:
        """An image dropped onto the window becomes the fluid, or the obstacles with Shift held
        (or when the panel says so)."""
        if not paths:
            return
        if self.three_d:
            self.panel.error = "dropped images become fluid or obstacles of 2D grids only"
            return
        as_obstacles = self._shift or self.drop_as == "obstacles"
        warned = None  # of a source that the obstacles now cover
        try:
            size = (self.sim.width, self.sim.height)
            if as_obstacles:
                mask = obstacle_mask(load_image(paths[0], size))
                if not self.panel.taken(lambda: self.sim.set_obstacles(mask)):
                    return
                warned = self.panel.warning
            else:
                mass, colour = load_fluid(paths[0], size, "uniform", self.sim.params.rest_mass)
                mass[self.sim.obstacles] = 0.0
                self.sim.write(mass=mass, colour=colour, velocity=np.zeros((self.sim.height, self.sim.width, 2)))
        except ValueError as error:
            self.panel.error = str(error)
            return
        more = f" (of {len(paths)} dropped, the first)" if len(paths) > 1 else ""
        self._say(f"{Path(paths[0]).name} became {'obstacles' if as_obstacles else 'fluid'}{more}")
        self.panel.warning = warned

    # --- commands ------------------------------------------------------------------------

    def command(self, name: str) -> None:
        """Do what a key or a panel button asks (see :data:`controls.CHAR_COMMANDS`)."""
        if name == "pause":
            self.running = not self.running
        elif name == "step":
            self.running = False
            self._single_step = True
        elif name == "reset":
            self.reset()
        elif name == "screenshot":
            self._screenshot_due = True
        elif name == "view":
            self.mode = controls.next_mode(self.mode, self.modes)
            self.colormap = self.scale = None
        elif name.startswith("slice"):
            self._slice_command(name)
        elif name == "checkpoints":
            self.checkpointing = not self.checkpointing
            self._last_checkpoint_step = self.sim.step_count
            state = (
                f"on: every {self.checkpoint_every} steps to {self.checkpoint_folder}/" if self.checkpointing else "off"
            )
            self._say(f"checkpoints {state}")
        elif name == "faster":
            self.steps_per_frame = controls.faster(self.steps_per_frame)
        elif name == "slower":
            self.steps_per_frame = controls.slower(self.steps_per_frame)
        elif name == "panel":
            self.panel.visible = not self.panel.visible
        elif name == "help":
            self.panel.help_visible = not self.panel.help_visible
        elif name == "quit":
            self._quit = True
        else:
            raise ValueError(
                f"command = {name!r} is not allowed: choose one of {sorted(set(controls.CHAR_COMMANDS.values()) | set(controls.KEY_COMMANDS.values()))}"
            )

    def _slice_command(self, name: str) -> None:
        if not self.three_d:
            self._say("slices are for 3D grids")
        elif name == "slice":
            self.set_slice_view(not self.slice_view)
        elif name == "slice axis":
            self.slice_axis = controls.next_axis(self.slice_axis)
            self.slice_index = self.sim.grid_size[SLICE_AXES.index(self.slice_axis)] // 2
        else:
            self.move_slice(1 if name == "slice forward" else -1)

    def set_slice_view(self, on: bool) -> None:
        """3D: show the slice (True) or the ray-marched view (False)."""
        self.slice_view = bool(on)
        self._orbit_from = None
        if self.mode not in self.modes:
            self.mode, self.colormap, self.scale = "colour", None, None

    def move_slice(self, step: float) -> None:
        """3D: move the slice ``step`` cells along its axis (within the grid)."""
        cells = self.sim.grid_size[SLICE_AXES.index(self.slice_axis)]
        self.slice_index = controls.move_slice(self.slice_index, cells, step)

    def reset(self, size: tuple[int, ...] | None = None) -> None:
        """Rebuild the scene (at ``size``, default the current grid), keeping the panel's parameters."""
        size = size or self.sim.grid_size
        try:
            sim = self._build(size, self.sim.params)
        except ValueError as error:
            self.panel.error = str(error)
            return
        self.sim.release()
        self.sim = sim
        self.panel.error = None  # an earlier refusal to rebuild is past
        self._end_tool()
        self.stats = None
        self._last_checkpoint_step = sim.step_count
        self._checkpoints = None
        self._last_diagnostics = -1e9

    def _say(self, text: str) -> None:
        """Show ``text`` as the latest news: in place of an earlier refusal too."""
        self.status = text
        self.panel.error = self.panel.warning = None
        if not self.quiet:
            print(f"reflow view: {text}")

    # --- the mouse tools -----------------------------------------------------------------

    def _end_tool(self) -> None:
        if self._tool == "push" and self.sim is not None:
            self.sim.set_brush(None)
        self._tool = self._tool_button = self._last_point = None
        self._drag_velocity = (0.0, 0.0)

    def _apply_tool(self, steps: int) -> None:
        if self._tool is None or self._cursor is None:
            return
        sim = self.sim
        point = self.grid_point(self._cursor)
        radius = self.brush_radius
        if not all(map(math.isfinite, point)):  # a minimised window: nothing under the cursor
            return
        if self._tool == "push" and not controls.in_grid(point, (sim.width, sim.height)):
            sim.set_brush(None)  # off the grid the push lets go, and takes hold again where it comes back
            self._last_point = None
            return
        if self._tool == "push":
            elapsed = steps * sim.params.dt
            velocity = controls.drag_velocity(self._last_point, point, elapsed, sim.params.max_speed)
            self._drag_velocity = controls.smooth(self._drag_velocity, velocity)
            strength = min(self.brush_strength, 1.0 / sim.params.dt)
            sim.set_brush(point, radius, self._drag_velocity, strength)
        elif self._tool == "paint":
            for at in controls.stroke_points(self._last_point, point, max(radius / 2.0, 0.5)):
                try:
                    self.painted_mass += sim.paint(at, radius, colour=self.paint_colour, density=self.paint_density)
                except ValueError:
                    pass  # the disc covers no fluid cell (all obstacle, or off the grid)
        else:
            mask = controls.stroke_mask((sim.width, sim.height), self._last_point, point, radius)
            solid = sim.obstacles
            new = solid | mask if self._tool == "obstacle" else solid & ~mask
            if (new != solid).any():
                self.panel.taken(lambda: sim.set_obstacles(new))  # a source they cover is warned of in the panel
        self._last_point = point

    # --- the loop ------------------------------------------------------------------------

    def run(self, frames: int | None = None) -> int:
        """Run until Esc or the window closes, the script ends, or ``frames`` frames have been
        drawn. Closes the viewer and returns the number of frames drawn."""
        script = iter(self._script(self)) if self._script is not None else None
        wait = 0
        try:
            while not self._quit and not self.window.should_close():
                if frames is not None and self.frames >= frames:
                    break
                self.window.glfw.poll_events()
                if script is not None and wait <= 0:
                    try:
                        wait = next(script) or 1
                    except StopIteration:
                        break
                self.frame()
                wait -= 1
        except BaseException as error:  # e.g. Ctrl+C: the recording is dropped, as any interrupted write
            self.close(error)
            raise
        self.close()
        return self.frames

    def frame(self) -> None:
        """One frame: tool, steps, diagnostics, picture, panel, recording, screenshot, swap."""
        now = time.perf_counter()
        self._follow_window(now)
        steps = self.steps_per_frame if self.running else (1 if self._single_step else 0)
        self._single_step = False
        self._apply_tool(steps)
        if steps:
            self._step(steps, now)
        if (
            self.checkpointing
            and self.sim.step_count // self.checkpoint_every > self._last_checkpoint_step // self.checkpoint_every
        ):
            self._save_checkpoint()
        if now - self._last_diagnostics >= DIAGNOSTICS_EVERY:
            self.stats = self.sim.diagnostics()
            self._last_diagnostics = now
        self.draw()
        self._draw_gui()
        minimised = 0 in self.window.framebuffer_size  # nothing shown: nothing to record until it is back
        if (self._writer is not None or self._screenshot_due) and not minimised:
            frame = self.read_frame()
            if self._writer is not None:
                self._record_size = self._record_size or (frame.shape[1], frame.shape[0])
                self._writer.append(letterbox(frame, self._record_size))
                self.recorded_frames += 1
            if self._screenshot_due:
                self._save_screenshot(frame)
        self.window.glfw.swap_buffers(self.window.handle)
        self.frames += 1
        if now - self._fps_since >= FPS_EVERY:
            self.fps = (self.frames - self._fps_frames) / (now - self._fps_since)
            self._fps_since, self._fps_frames = now, self.frames

    def _step(self, steps: int, now: float) -> None:
        if now - self._last_timing >= TIMING_EVERY:
            self.pass_ms = self.sim.timed_step()
            self._last_timing = now
            steps -= 1
        if steps:
            self.sim.step(steps)

    def _follow_window(self, now: float) -> None:
        """``--grid window``: rebuild at the grid that fills the window once its size has settled."""
        if self.grid_mode != "window" or self.three_d:
            return
        wanted = controls.grid_for_area(self._view_area(), self.pixels_per_cell)
        if wanted == (self.sim.width, self.sim.height):
            self._pending_size = None
        elif self._pending_size is None or self._pending_size[0] != wanted:
            self._pending_size = (wanted, now)
        elif now - self._pending_size[1] >= REBUILD_DELAY:
            self._pending_size = None
            self.reset(wanted)

    # --- drawing -------------------------------------------------------------------------

    def draw(self) -> None:
        """Draw the simulation into the window's back buffer, straight from its state buffers."""
        sim, ctx = self.sim, self.ctx
        program = draw_program(ctx, "fullscreen.glsl", "view_fragment.glsl", sim.shader_defines())
        try:
            uniforms = shading.shading_uniforms(
                sim.params, sim.grid_size, self.mode, colormap=self.colormap, scale=self.scale
            )
        except ValueError as error:
            self.panel.error = str(error)
            self.colormap = self.scale = None
            uniforms = shading.shading_uniforms(sim.params, sim.grid_size, self.mode)
        viewport = self.viewport()
        if self.three_d:
            aspect = viewport.width / max(viewport.height, 1.0)
            uniforms.update(shading.volume_uniforms(sim.grid_size, self.camera, aspect, BACKGROUND))
            uniforms.update(shading.slice_uniforms(sim.grid_size, self.slice_axis, self.slice_index))
            uniforms["show_volume"] = not self.slice_view
        uniforms["viewport"] = (viewport.x, viewport.y, viewport.width, viewport.height)
        uniforms["background"] = BACKGROUND
        uniforms["cursor"] = self._cursor_ring()
        set_uniforms([program], uniforms)
        vao = self._vaos.get(id(program))
        if vao is None:
            vao = self._vaos[id(program)] = ctx.vertex_array(program, [])
        width, height = self.window.framebuffer_size
        ctx.screen.use()
        ctx.viewport = (0, 0, width, height)
        ctx.scissor = None
        ctx.disable(moderngl.BLEND | moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        sim.bind_state()
        vao.render(moderngl.TRIANGLES, vertices=3)

    def _cursor_ring(self) -> tuple[float, float, float, float]:
        if self.three_d or self._cursor is None or (self._tool is None and self._gui_wants_mouse()):
            return NO_CURSOR
        x, y = self.grid_point(self._cursor)
        if not controls.in_grid((x, y), (self.sim.width, self.sim.height)):  # (NaN: a minimised window)
            return NO_CURSOR
        return (x, y, self.brush_radius, 1.0)

    def _draw_gui(self) -> None:
        imgui = self._imgui
        self._gui.process_inputs()
        imgui.new_frame()
        self.panel.draw(self.window.ui_scale)
        imgui.render()
        self._gui.render(imgui.get_draw_data())

    def read_frame(self) -> np.ndarray:
        """What the window shows now (before the buffers swap): (H, W, 3) uint8, image order."""
        width, height = self.window.framebuffer_size
        data = self.ctx.screen.read(viewport=(0, 0, width, height), components=3, alignment=1)
        # moderngl selects GL_COLOR_ATTACHMENT0 as the read buffer, which the default framebuffer
        # refuses (GL_INVALID_OPERATION) while reading its back buffer as it should: clear the flag.
        _ = self.ctx.error
        frame = np.frombuffer(data, np.uint8).reshape(height, width, 3)[::-1]
        self.last_frame = np.ascontiguousarray(frame)
        return self.last_frame

    @property
    def recording(self) -> bool:
        return self._writer is not None

    # --- files ---------------------------------------------------------------------------

    def _save_screenshot(self, frame: np.ndarray) -> None:
        from PIL import Image

        from ..io.atomic import atomic_write

        self._screenshot_due = False
        stem = self.name
        path = self.screenshots / f"reflow-{stem}-{self.sim.step_count:08d}.png"
        counter = 1
        while path.exists():
            path = self.screenshots / f"reflow-{stem}-{self.sim.step_count:08d}-{counter}.png"
            counter += 1
        try:
            self.screenshots.mkdir(parents=True, exist_ok=True)
            with atomic_write(path) as file:
                Image.fromarray(frame).save(file, format="PNG")
        except OSError as error:
            self.panel.error = f"cannot write {path}: {error.strerror or error}"
            return
        self.last_screenshot = path
        self._say(f"wrote {path}")

    def _series_folder(self) -> Path:
        """A new folder in the checkpoint folder, named by the time, for a series of checkpoints: a
        reset's or another session's steps start again at 0, and their names would be the same."""
        stamp = time.strftime("%Y%m%d-%H%M%S")
        names = (f"run-{stamp}" + (f"-{n}" if n > 1 else "") for n in itertools.count(1))
        return next(self.checkpoint_folder / name for name in names if not (self.checkpoint_folder / name).exists())

    def _save_checkpoint(self) -> None:
        from ..io.checkpoint import CheckpointSeries

        try:
            if self._checkpoints is None:  # a series a simulation: a reset starts another, in a folder of its own
                self._checkpoints = CheckpointSeries(self._series_folder())
            held = self.sim.brush if self._tool == "push" else None  # the mouse's, not the run's: not saved
            if held is not None:
                self.sim.set_brush(None)
            try:
                path = self._checkpoints.save(self.sim)
            finally:
                if held is not None:
                    self.sim.set_brush(**held)
        except OSError as error:
            self.panel.error = f"cannot write a checkpoint in {self.checkpoint_folder}: {error.strerror or error}"
            self.checkpointing = False
            return
        self._last_checkpoint_step = self.sim.step_count
        self._say(f"wrote {path}")

    # --- the end -------------------------------------------------------------------------

    def close(self, interrupted: BaseException | None = None) -> None:
        """Finish the recording and release the simulation, the panel and the window. ``interrupted``:
        the error that ends the viewer; the recording is then dropped and the previous file kept."""
        if self._closed:
            return
        self._closed = True
        error = None
        if self._writer is not None:
            writer, self._writer = self._writer, None
            try:
                if interrupted is not None:
                    writer.__exit__(type(interrupted), interrupted, interrupted.__traceback__)
                else:
                    writer.__exit__(None, None, None)
            except (RuntimeError, OSError, ValueError) as exc:  # e.g. a full disk: raised once all is released
                error = exc if interrupted is None else None
            else:
                if interrupted is not None and writer.kind == "png":  # each frame was written as it came
                    self._say(f"interrupted: {self.record_path}/ holds the {writer.frames} frames recorded")
                elif interrupted is not None:
                    self._say(f"interrupted: {self.record_path} not written")
                elif writer.frames:
                    self._say(f"wrote {self.record_path}: {writer.frames} frames")
                else:
                    self._say(f"recorded no frame: {self.record_path} not written")
        if getattr(self, "_gui", None) is not None:
            if self.window is not None:  # an interrupted GL call may have left its error for the panel's teardown
                for _ in range(16):
                    if self.window.ctx.error == "GL_NO_ERROR":
                        break
            self._gui.shutdown()
            self._imgui.destroy_context(self._gui_context)
            self._gui = None
        if self.sim is not None:
            self.sim.release()
        if self.window is not None:
            forget(self.window.ctx)
            self._vaos = {}
            self.window.close()
        if error is not None:
            raise error

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
