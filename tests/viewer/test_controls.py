"""The viewer's pure parts, without a window: the input mapping, the panel's change handlers,
and what ``reflow view SOURCE`` shows."""

import math
import types

import numpy as np
import pytest
from PIL import Image

import reflow
from reflow.render import Camera
from reflow.render.shading import RENDER_MODES
from reflow.viewer import controls
from reflow.viewer.controls import Rect


def test_constants_are_glfws():
    glfw = pytest.importorskip("glfw")
    assert (controls.RELEASE, controls.PRESS, controls.REPEAT) == (glfw.RELEASE, glfw.PRESS, glfw.REPEAT)
    assert (controls.MOUSE_LEFT, controls.MOUSE_RIGHT) == (glfw.MOUSE_BUTTON_LEFT, glfw.MOUSE_BUTTON_RIGHT)
    assert (controls.MOD_SHIFT, controls.MOD_CONTROL) == (glfw.MOD_SHIFT, glfw.MOD_CONTROL)
    assert (controls.KEY_ESCAPE, controls.KEY_TAB) == (glfw.KEY_ESCAPE, glfw.KEY_TAB)
    assert (controls.KEY_LEFT_SHIFT, controls.KEY_RIGHT_SHIFT) == (glfw.KEY_LEFT_SHIFT, glfw.KEY_RIGHT_SHIFT)


@pytest.mark.parametrize(
    "char,command",
    [(" ", "pause"), (".", "step"), ("r", "reset"), ("R", "reset"), ("s", "screenshot"), ("S", "screenshot"),
     ("v", "view"), ("V", "view"), ("c", "checkpoints"), ("+", "faster"), ("=", "faster"), ("-", "slower"),
     ("h", "help"), ("H", "help"), ("x", "slice"), ("X", "slice"), ("a", "slice axis"), ("[", "slice back"),
     ("]", "slice forward"), ("q", None), ("_", None)],
)  # fmt: skip
def test_typed_characters(char, command):
    assert controls.command_for_char(ord(char)) == command


def test_keys_act_on_press_only():
    assert controls.command_for_key(controls.KEY_ESCAPE, controls.PRESS) == "quit"
    assert controls.command_for_key(controls.KEY_ESCAPE, controls.RELEASE) is None
    assert controls.command_for_key(controls.KEY_ESCAPE, controls.REPEAT) is None
    assert controls.command_for_key(controls.KEY_TAB, controls.PRESS) == "panel"
    assert controls.command_for_key(65, controls.PRESS) is None  # A: typed, handled as a character


def test_every_key_in_the_help_has_a_binding():
    commands = set(controls.CHAR_COMMANDS.values()) | set(controls.KEY_COMMANDS.values())
    assert commands == {"pause", "step", "reset", "screenshot", "view", "checkpoints", "faster", "slower", "help"} | {
        "quit",
        "panel",
        "slice",
        "slice axis",
        "slice back",
        "slice forward",
    }
    assert len(controls.KEY_HELP) == 13


def test_orbit_turns_the_grid_with_the_drag_and_keeps_the_camera_valid():
    camera = Camera(azimuth=170.0, elevation=80.0)
    turned = controls.orbit(camera, -50.0, 100.0)  # left by 50 and down by 100 screen units
    assert turned.azimuth == pytest.approx(-170.0)  # 190 wrapped
    assert turned.elevation == 89.0  # clamped short of straight above
    assert controls.orbit(turned, 0.0, -1e4).elevation == -89.0
    assert controls.zoom(camera, 1.0).zoom == pytest.approx(1.1)
    assert controls.zoom(camera, -100.0).zoom == controls.MIN_ZOOM
    assert controls.zoom(camera, 1000.0).zoom == 100.0


def test_slices_move_within_the_grid():
    assert controls.move_slice(3, 8, 1) == 4 and controls.move_slice(3, 8, -2.4) == 1
    assert controls.move_slice(0, 8, -1) == 0 and controls.move_slice(7, 8, 5) == 7
    assert [controls.next_axis(a) for a in "xyz"] == ["y", "z", "x"]


def test_shift_is_tracked_from_its_keys():
    held = controls.shift_held(False, controls.KEY_LEFT_SHIFT, controls.PRESS)
    assert held and controls.shift_held(held, 65, controls.PRESS)
    assert not controls.shift_held(held, controls.KEY_LEFT_SHIFT, controls.RELEASE)
    assert controls.shift_held(False, controls.KEY_RIGHT_SHIFT, controls.REPEAT)


def test_mouse_tools():
    left, right, shift = controls.MOUSE_LEFT, controls.MOUSE_RIGHT, controls.MOD_SHIFT
    assert controls.tool_for_button(left, 0) == "push"
    assert controls.tool_for_button(left, shift) == "paint"
    assert controls.tool_for_button(left, shift | controls.MOD_CONTROL) == "paint"
    assert controls.tool_for_button(right, 0) == "obstacle"
    assert controls.tool_for_button(right, shift) == "erase"
    assert controls.tool_for_button(controls.MOUSE_MIDDLE, 0) is None


def test_fit_letterboxes_and_pillarboxes():
    # a 2:1 grid in a square: bars above and below
    assert controls.fit((100, 50), Rect(0, 0, 400, 400)) == Rect(0, 100, 400, 200)
    # a 1:2 grid in a wide area left of a panel: bars at the sides
    assert controls.fit((50, 100), Rect(0, 0, 600, 400)) == Rect(200, 0, 200, 400)
    assert controls.view_area((1000, 600), 300) == Rect(0, 0, 700, 600)


def test_window_to_grid_flips_y_and_scales():
    grid, window = (96, 64), (384, 256)
    viewport = controls.fit(grid, controls.view_area(window))
    assert controls.window_to_grid((0, 0), window, window, viewport, grid) == (0.0, 64.0)  # top left
    assert controls.window_to_grid((384, 256), window, window, viewport, grid) == (96.0, 0.0)  # bottom right
    assert controls.window_to_grid((2, 254), window, window, viewport, grid) == (0.5, 0.5)  # cell (0, 0)'s centre


def test_a_minimised_window_shows_no_grid_under_the_cursor():
    grid = (96, 64)
    for window, viewport in (((0, 0), controls.Rect(0, 0, 0, 0)), ((384, 256), controls.Rect(0, 0, 0, 256))):
        point = controls.window_to_grid((10, 10), window, window, viewport, grid)
        assert all(math.isnan(c) for c in point) and not controls.in_grid(point, grid)


def test_window_to_grid_on_a_hidpi_screen_with_letterboxing_and_a_panel():
    """A window of 500 x 300 screen units with a 1000 x 600 pixel framebuffer (scale 2); the panel
    takes 200 pixels at the right; a 100 x 100 grid fits the 800 x 600 area pillarboxed at x 100..700."""
    grid, window, framebuffer = (100, 100), (500, 300), (1000, 600)
    viewport = controls.fit(grid, controls.view_area(framebuffer, 200))
    assert viewport == Rect(100, 0, 600, 600)
    to_grid = lambda p: controls.window_to_grid(p, window, framebuffer, viewport, grid)
    assert to_grid((50, 300)) == (0.0, 0.0)  # the grid's bottom left corner: pixel (100, 0)
    assert to_grid((350, 0)) == (100.0, 100.0)  # its top right: pixel (700, 600)
    assert to_grid((200, 150)) == (50.0, 50.0)
    assert not controls.in_grid(to_grid((20, 150)), grid)  # in the bar
    assert not controls.in_grid(to_grid((450, 150)), grid)  # over the panel
    for point in ((0.0, 0.0), (12.5, 77.25), (99.0, 3.0)):
        back = controls.window_to_grid(
            controls.grid_to_window(point, window, framebuffer, viewport, grid), window, framebuffer, viewport, grid
        )
        assert back == pytest.approx(point)


def test_window_to_grid_with_a_different_scale_per_axis():
    window, framebuffer, grid = (400, 300), (600, 600), (10, 10)
    viewport = Rect(0, 0, 600, 600)
    assert controls.window_to_framebuffer((400, 0), window, framebuffer) == (600.0, 600.0)
    assert controls.window_to_grid((200, 150), window, framebuffer, viewport, grid) == (5.0, 5.0)


def test_grid_and_window_sizes():
    assert controls.grid_for_area(Rect(0, 0, 320, 161), 4) == (80, 40)
    assert controls.window_size_for((96, 64), (1280, 800), 0) == (96 * 10, 64 * 10)  # 85 percent of the screen
    width, height = controls.window_size_for((256, 192), (1280, 800), 340, 560)
    assert (width - 340, height) == (256 * 2, 560)  # tall enough for the panel, the grid letterboxed
    assert controls.window_size_for((256, 192), (1280, 800), 340, 2000) == (340 + 512, 680)  # as the screen allows
    assert controls.window_size_for((4096, 4096), (1280, 800), 0) == (680, 680)  # shrunk to fit


def test_steps_per_frame_ladder():
    assert controls.faster(4) == 6 and controls.faster(5) == 6 and controls.faster(128) == 128
    assert controls.slower(6) == 4 and controls.slower(5) == 4 and controls.slower(1) == 1
    assert controls.faster(500) == 500


def test_modes_cycle():
    modes = RENDER_MODES
    assert controls.next_mode(modes[-1], modes) == modes[0]
    assert controls.next_mode(modes[0], modes) == modes[1]


def test_scroll_sizes_the_brush_within_bounds():
    assert controls.scroll_radius(10.0, 1, 50) == pytest.approx(11.5)
    assert controls.scroll_radius(10.0, -1, 50) == pytest.approx(10.0 / 1.15)
    assert controls.scroll_radius(1.0, -5, 50) == 1.0
    assert controls.scroll_radius(40.0, 5, 50) == 50.0


def test_drag_velocity_is_cells_per_unit_time_and_clamped():
    assert controls.drag_velocity(None, (5.0, 5.0), 4.0, 1.0) == (0.0, 0.0)  # a new drag
    assert controls.drag_velocity((0.0, 0.0), (2.0, -1.0), 4.0, 1.0) == (0.5, -0.25)  # 4 steps of dt 1
    assert controls.drag_velocity((0.0, 0.0), (20.0, -40.0), 4.0, 0.6) == (0.6, -0.6)
    assert controls.drag_velocity((0.0, 0.0), (2.0, 0.0), 0.0, 1.0) == (0.0, 0.0)  # paused
    assert controls.smooth((0.0, 1.0), (1.0, 0.0)) == (0.5, 0.5)


def test_strokes_leave_no_gaps():
    points = controls.stroke_points((0.0, 0.0), (10.0, 0.0), 3.0)
    assert len(points) == 4 and points[-1] == (10.0, 0.0) and points[0] == pytest.approx((2.5, 0.0))
    assert controls.stroke_points(None, (1.0, 2.0), 3.0) == [(1.0, 2.0)]
    mask = controls.stroke_mask((20, 10), (2.0, 5.0), (18.0, 5.0), 1.0)
    assert mask[4:6, 2:18].all() and not mask[:3].any() and not mask[7:].any()
    assert mask.shape == (10, 20)
    disc = controls.stroke_mask((20, 10), None, (10.0, 5.0), 2.0)
    assert disc.sum() == 12 and disc[5, 10] and not disc[5, 13]


def test_scene_for_images_scene_files_and_names(tmp_path):
    from reflow.viewer.app import scene_for

    path = tmp_path / "photo.png"
    Image.new("RGBA", (40, 20), (255, 0, 0, 255)).save(path)
    fluid = scene_for(path, width=64)
    assert (fluid.width, fluid.height) == (64, 32) and fluid.fluid[0].picture.file == path
    walls = scene_for(path, size=(30, 20), obstacles=True)
    assert (walls.width, walls.height) == (30, 20) and walls.obstacles[0].picture.file == path and walls.sources
    assert scene_for("dam-break").name == "dam-break"  # a built-in is named by its name
    assert scene_for(None).name == "two-sources"
    with pytest.raises(ValueError, match="obstacles"):
        scene_for("dam-break", obstacles=True)
    with pytest.raises(ValueError, match="neither a scene file nor a built-in"):
        scene_for("nothing-like-it")


def test_panel_handlers_without_a_window():
    from reflow.viewer.panel import Panel

    sim = reflow.Simulation(32, 24)
    sim.write(mass=np.full((24, 32), 0.5))
    panel = Panel(types.SimpleNamespace(sim=sim))
    assert panel.apply(dt=0.5, stiffness=0.3)
    assert sim.params.dt == 0.5 and sim.params.stiffness == 0.3 and panel.error is None
    before = sim.params.diffusion_radius
    assert not panel.apply(diffusion_radius=0.7)
    assert "diffusion_radius" in panel.error and sim.params.diffusion_radius == before
    assert not panel.apply(viscosty=0.1)  # a typo is refused, not raised
    assert "viscosty" in panel.error
    assert panel.apply(dt=1.0, stiffness=1.0)  # taken, with the warning shown in the panel
    assert sim.params.stiffness == 1.0 and "speed of sound" in panel.warning and panel.error is None
    assert panel.apply(stiffness=0.25) and panel.warning is None

    first = sim.add_source((8.0, 12.0), 3.0, velocity=(0.2, 0.0), rate=1.0)
    sim.add_sink((28.0, 12.0), size=(4.0, 24.0))
    sim.step(5)
    injected = sim.injected_mass()
    assert [e.kind for e in panel.emitters()] == ["source", "sink"]
    assert panel.apply_emitter(0, rate=2.0, colour=(0.0, 1.0, 0.0))
    assert [e.kind for e in panel.emitters()] == ["source", "sink"]  # the edited source keeps its place,
    assert [e.kind for e in sim.emitters] == ["source", "sink"]  # in the panel and in the order they act in
    replaced = panel.emitters()[0]
    assert replaced is not first and replaced.rate == 2.0 and replaced.velocity == (0.2, 0.0)
    assert sim.injected_mass() == pytest.approx(injected)  # what the old one added stays counted
    assert not panel.apply_emitter(0, rate=-1.0) and "rate" in panel.error
    assert panel.emitters()[0] is replaced
    assert panel.apply_emitter(0, velocity=(0.9, 0.0))  # taken, and what the step does to it shown
    assert "is beyond max_speed" in panel.warning and panel.emitters()[0].velocity == (0.9, 0.0)
    assert panel.apply_emitter(1, rate=0.5) and panel.warning is None
