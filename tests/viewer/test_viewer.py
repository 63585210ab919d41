"""The viewer in a real window (Xvfb when there is no display), driven by scripted input
through the same handlers that GLFW's callbacks call."""

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

from reflow.render.shading import RENDER_MODES
from reflow.viewer import controls
from reflow.viewer.app import Viewer
from reflow.viewer.controls import (
    KEY_LEFT_SHIFT,
    KEY_TAB,
    MOD_CONTROL,
    MOD_SHIFT,
    MOUSE_LEFT,
    MOUSE_RIGHT,
    PRESS,
    RELEASE,
)
from reflow.viewer.panel import WIDTH as PANEL_WIDTH

GRID = (96, 64)
WINDOW = (PANEL_WIDTH + 4 * GRID[0], 4 * GRID[1])  # the panel beside the grid at 4 pixels a cell

pytestmark = pytest.mark.usefixtures("display")


def open_viewer(source, tmp_path, script, **kwargs):
    options = {"window_size": WINDOW, "screenshots": tmp_path, "quiet": True, "steps_per_frame": 2}
    return Viewer(source, script=script, **{**options, **kwargs})


def move(viewer, point):
    viewer.on_cursor_pos(*viewer.window_point(point))


def typed(viewer, text):
    for char in text:
        viewer.on_char(ord(char))


def drag(viewer, start, end, frames, button=MOUSE_LEFT, mods=0):
    """Press at ``start``, move to ``end`` over ``frames`` frames, release."""
    move(viewer, start)
    viewer.on_mouse_button(button, PRESS, mods)
    yield
    for k in range(1, frames + 1):
        t = k / frames
        move(viewer, (start[0] + t * (end[0] - start[0]), start[1] + t * (end[1] - start[1])))
        yield
    viewer.on_mouse_button(button, RELEASE, mods)


def centre_of_mass(sim):
    state = sim.read()
    mass = state["mass"].astype(np.float64)
    return (state["position"] * mass[..., None]).sum(axis=(0, 1)) / mass.sum()


def grid_picture(viewer, frame):
    """The window's frame sampled at every cell's centre: (H, W, 3), row 0 at the bottom."""
    vp = viewer.viewport()
    width, height = viewer.sim.width, viewer.sim.height
    xs = np.floor(vp.x + (np.arange(width) + 0.5) * vp.width / width).astype(int)
    ys = np.floor(vp.y + (np.arange(height) + 0.5) * vp.height / height).astype(int)
    rows = frame.shape[0] - 1 - ys  # the frame is in image order
    return frame[rows[:, None], xs[None, :]]


def test_the_window_shows_the_fluid_and_the_panel(still_scene, tmp_path):
    def script(v):
        yield 3
        typed(v, "s")
        yield

    viewer = open_viewer(still_scene, tmp_path, script)
    viewer.run()
    assert viewer.last_screenshot is not None and viewer.last_screenshot.parent == tmp_path
    frame = np.asarray(Image.open(viewer.last_screenshot))
    assert frame.shape == (WINDOW[1], WINDOW[0], 3)
    grid_part, panel_part = frame[:, : 4 * GRID[0]], frame[:, 4 * GRID[0] :]
    fluid = (grid_part[..., 2] > 150) & (grid_part[..., 0] < 100)  # the scene's blue
    assert 0.1 < fluid.mean() < 0.3  # 40 x 28 of 96 x 64 cells
    assert len(np.unique(panel_part.reshape(-1, 3), axis=0)) > 20  # text and widgets
    assert viewer.frames == 4


def test_a_left_drag_pushes_the_fluid_along_it(still_scene, tmp_path):
    result = {}

    def script(v):
        yield
        result["before"] = centre_of_mass(v.sim)
        yield from drag(v, (34.0, 32.0), (62.0, 32.0), 14)
        result["momentum"] = v.sim.momentum()
        result["after"] = centre_of_mass(v.sim)

    open_viewer(still_scene, tmp_path, script).run()
    shift = result["after"] - result["before"]
    assert shift[0] > 0.3 and abs(shift[1]) < 0.2 * shift[0]
    assert result["momentum"][0] > 0.0


def test_pause_stops_the_steps_and_dot_steps_once(still_scene, tmp_path):
    counts = []

    def script(v):
        yield 2
        typed(v, " ")
        counts.append(v.sim.step_count)
        yield 5
        counts.append(v.sim.step_count)
        typed(v, ".")
        yield
        counts.append(v.sim.step_count)
        yield 3
        counts.append(v.sim.step_count)
        typed(v, " ")
        yield 3
        counts.append(v.sim.step_count)

    viewer = open_viewer(still_scene, tmp_path, script)
    viewer.run()
    paused, still_paused, stepped, after, resumed = counts
    assert paused == 4 and still_paused == paused and stepped == paused + 1 and after == stepped
    assert resumed == stepped + 3 * viewer.steps_per_frame


def test_painting_adds_exactly_the_reported_mass(still_scene, tmp_path):
    result = {}

    def script(v):
        yield
        typed(v, " ")  # paused: only the paint changes the mass
        v.paint_colour = (1.0, 0.2, 0.1)
        yield
        result["before"] = v.sim.diagnostics()
        yield from drag(v, (8.0, 54.0), (88.0, 54.0), 10, mods=MOD_SHIFT)  # above the block: empty cells
        yield
        result["after"] = v.sim.diagnostics()
        result["painted"] = v.painted_mass
        result["state"] = v.sim.read()

    open_viewer(still_scene, tmp_path, script).run()
    before, after, painted = result["before"], result["after"], result["painted"]
    assert painted > 50.0  # a stripe 80 cells long and a brush 12 cells wide, filled to the rest density
    assert after["mass"] == pytest.approx(before["mass"] + painted, rel=1e-6)
    assert after["injected"] - before["injected"] == pytest.approx(painted, rel=1e-9)
    red = result["state"]["colour"][54, 10:86]
    assert np.allclose(red, (1.0, 0.2, 0.1), atol=1e-5)


def test_a_panel_change_reaches_the_simulation_and_a_bad_one_is_shown(tmp_path):
    result = {}

    def script(v):
        yield
        assert v.panel.apply(viscosity=0.05, gravity=(0.0, -0.01))
        result["params"] = v.sim.params
        assert not v.panel.apply(viscosity=5.0)  # beyond the explicit limit nu dt <= h^2 / 8
        result["error"] = v.panel.error
        result["kept"] = v.sim.params.viscosity
        source = v.panel.emitters()[0]
        assert v.panel.apply_emitter(0, colour=(1.0, 0.0, 0.0))
        result["replaced"] = (source, v.panel.emitters()[0])
        assert not v.panel.apply_emitter(0, colour=(2.0, 0.0, 0.0))
        result["colour_error"] = v.panel.error
        yield 3  # and it keeps running

    viewer = open_viewer("two-sources", tmp_path, script, size=GRID)
    viewer.run()
    assert result["params"].viscosity == 0.05 and result["params"].gravity == (0.0, -0.01)
    assert "viscosity" in result["error"] and result["kept"] == 0.05
    old, new = result["replaced"]
    assert new.colour == (1.0, 0.0, 0.0) and new.position == old.position and new.velocity == old.velocity
    assert "colour" in result["colour_error"]
    assert viewer.frames == 4


def test_the_window_shows_what_sim_render_draws_in_every_mode(tmp_path):
    pictures = []

    def script(v):
        yield 20  # let the dam break: velocities, vorticity and pressure everywhere
        typed(v, " ")
        v.on_key(KEY_TAB, 0, PRESS, 0)  # hide the panel: the grid fills the window
        v.on_key(KEY_TAB, 0, RELEASE, 0)
        for index, mode in enumerate(RENDER_MODES):
            if index:
                typed(v, "v")
            typed(v, "s")
            yield
            assert v.mode == mode
            pictures.append((mode, grid_picture(v, v.last_frame), v.sim.render(mode)))

    open_viewer("dam-break", tmp_path, script, size=GRID).run()
    assert [mode for mode, _, _ in pictures] == list(RENDER_MODES)
    for mode, window, rendered in pictures:
        difference = np.abs(window.astype(int) - rendered.astype(int))
        assert difference.max() <= 2, mode
        assert rendered.std() > 5, mode  # the picture has something in it


def test_recording_writes_every_frame_the_window_shows(still_scene, tmp_path):
    out = tmp_path / "session.mp4"
    viewer = Viewer(still_scene, window_size=(300, 200), record=out, quiet=True, panel=False)
    assert viewer.run(frames=6) == 6
    frames = iio.imread(out, index=None)
    assert frames.shape == (6, 200, 300, 3)
    assert frames[-1].max() > 100
    assert np.abs(frames[-1].astype(int) - viewer.last_frame.astype(int)).mean() < 3  # H.264 is lossy


def test_obstacles_are_drawn_and_erased_with_the_right_button(still_scene, tmp_path):
    result = {}

    def script(v):
        yield
        v.brush_radius = 2.0
        yield from drag(v, (10.0, 10.0), (10.0, 50.0), 6, button=MOUSE_RIGHT)
        result["drawn"] = v.sim.obstacles
        yield from drag(v, (10.0, 30.0), (10.0, 30.0), 1, button=MOUSE_RIGHT, mods=MOD_SHIFT)
        result["erased"] = v.sim.obstacles

    open_viewer(still_scene, tmp_path, script).run()
    drawn, erased = result["drawn"], result["erased"]
    assert drawn[10:50, 9:11].all() and drawn.sum() < 5 * 44
    assert not erased[29:31, 9:11].any() and erased[12:26, 9:11].all()


def test_scroll_sizes_the_brush_and_keys_change_the_steps(still_scene, tmp_path):
    result = {}

    def script(v):
        move(v, (48.0, 32.0))
        radius = v.brush_radius
        v.on_scroll(0.0, 2.0)
        result["radius"] = (radius, v.brush_radius)
        typed(v, "++-")
        result["steps"] = v.steps_per_frame
        yield

    open_viewer(still_scene, tmp_path, script).run()
    before, after = result["radius"]
    assert after == pytest.approx(before * controls.SCROLL_FACTOR**2)
    assert result["steps"] == controls.faster(2)


def test_a_dropped_image_becomes_fluid_or_with_shift_obstacles(still_scene, tmp_path):
    picture = np.zeros((64, 96, 4), np.uint8)
    picture[..., 3] = 255
    picture[:, :48] = (255, 220, 120, 255)  # left half light yellow, right half black
    path = tmp_path / "drop.png"
    Image.fromarray(picture).save(path)
    result = {}

    def script(v):
        yield
        v.on_drop([str(path)])
        result["fluid"] = v.sim.read()
        v.sim.add_source((80.0, 32.0), 3.0)  # where the dark half will be
        v.on_key(KEY_LEFT_SHIFT, 0, PRESS, 0)
        v.on_drop([str(path), str(path)])
        v.on_key(KEY_LEFT_SHIFT, 0, RELEASE, MOD_SHIFT)
        result["solid"], result["warning"], result["status"] = v.sim.obstacles, v.panel.warning, v.status
        v.on_drop([str(tmp_path / "missing.png")])
        result["error"] = v.panel.error
        result["rest"] = v.sim.params.rest_mass
        yield

    open_viewer(still_scene, tmp_path, script).run()
    fluid = result["fluid"]
    assert np.allclose(fluid["mass"], result["rest"]) and np.allclose(
        fluid["colour"][:, :40], (1.0, 220 / 255, 120 / 255), atol=1e-5
    )
    solid = result["solid"]
    assert solid[:, 50:].all() and not solid[:, :46].any()  # the dark half
    assert "now covers no fluid cell" in result["warning"]  # in the panel, as every warning
    assert result["status"] == "drop.png became obstacles (of 2 dropped, the first)"
    assert "missing.png" in result["error"]


def test_reset_rebuilds_the_scene_and_keeps_the_panel_parameters(still_scene, tmp_path):
    result = {}

    def script(v):
        yield 3
        v.panel.apply(stiffness=0.2)
        typed(v, "r")
        result["after"] = (v.sim.step_count, v.sim.params.stiffness, v.sim.total_mass(), v.sim.params.rest_mass)
        yield

    open_viewer(still_scene, tmp_path, script).run()
    steps, stiffness, mass, rest = result["after"]
    assert steps == 0 and stiffness == 0.2 and mass == pytest.approx(40 * 28 * rest)


def test_a_checkpoint_taken_while_pushing_holds_no_brush(still_scene, tmp_path):
    """The push tool's brush is the mouse's, not the run's: a resumed run is not pushed forever."""
    import reflow

    folder = tmp_path / "checkpoints"

    def script(v):
        typed(v, "c")
        yield from drag(v, (34.0, 32.0), (62.0, 32.0), 8)  # 16 steps, a checkpoint every 4

    open_viewer(still_scene, tmp_path, script, checkpoints=folder, checkpoint_every=4).run()
    saved = sorted(folder.rglob("*.npz"))
    assert saved and all(reflow.Simulation.load(path).brush is None for path in saved)


def test_a_recording_cut_short_by_an_interrupt_keeps_the_previous_file(still_scene, tmp_path):
    out = tmp_path / "session.gif"
    out.write_bytes(b"the previous recording")

    def script(v):
        yield 3
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        open_viewer(still_scene, tmp_path, script, record=out, panel=False).run()
    assert out.read_bytes() == b"the previous recording"


def test_a_folder_recording_cut_short_says_what_it_holds(still_scene, tmp_path, capsys):
    """Frames of a folder are written one by one: an interrupt leaves those recorded, and says so."""

    def script(v):
        yield 3
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        open_viewer(still_scene, tmp_path, script, record=tmp_path / "frames/", panel=False, quiet=False).run()
    frames = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert f"interrupted: {tmp_path / 'frames'}/ holds the {len(frames)} frames recorded" in capsys.readouterr().out


def test_news_replaces_an_earlier_refusal(still_scene, tmp_path):
    image = tmp_path / "blob.png"
    Image.fromarray(np.full((8, 8, 4), 255, np.uint8)).save(image)
    shown = []

    def script(v):
        v.on_drop([str(tmp_path / "missing.png")])
        shown.append(v.panel.error)
        v.on_drop([str(image)])
        shown.append((v.panel.error, v.status))
        yield

    open_viewer(still_scene, tmp_path, script).run()
    assert shown[0] and "missing.png" in shown[0]
    assert shown[1] == (None, "blob.png became fluid")


def test_checkpoints_are_saved_while_switched_on_each_series_in_a_folder_of_its_own(still_scene, tmp_path):
    """A reset's or another session's steps start again at 0: each series writes a folder of its
    own, and none touches another's."""
    folder = tmp_path / "checkpoints"

    def script(v):
        typed(v, "c")
        yield 6  # 12 steps, a checkpoint every 4
        typed(v, "c")
        yield 4
        typed(v, "r")
        typed(v, "c")
        yield 4

    for _ in range(2):
        open_viewer(still_scene, tmp_path, script, checkpoints=folder, checkpoint_every=4).run()
    series = sorted(folder.iterdir())  # run-<date>-<time>, then -2, -3 ... within a second
    assert len(series) == 4 and all(s.name.startswith("run-") for s in series)
    names = [sorted(p.name for p in s.iterdir()) for s in series]
    assert names == [[f"checkpoint_{step:010d}.npz" for step in steps] for steps in ((4, 8, 12), (4, 8)) * 2]


def test_the_grid_follows_the_window_when_asked(still_scene, tmp_path, monkeypatch):
    monkeypatch.setattr("reflow.viewer.app.REBUILD_DELAY", 0.0)
    sizes = []

    def script(v):
        sizes.append((v.sim.width, v.sim.height))
        v.window.glfw.set_window_size(v.window.handle, 200, 120)
        for _ in range(20):
            yield
            if (v.sim.width, v.sim.height) != sizes[0]:
                break
        sizes.append((v.sim.width, v.sim.height))

    open_viewer(
        still_scene, tmp_path, script, grid="window", pixels_per_cell=4, window_size=(320, 160), panel=False
    ).run()
    assert sizes == [(80, 40), (50, 30)]


def test_a_window_too_small_for_the_scene_says_so(tmp_path):
    """The built-in scene's sources, in fractions of the grid, cover no cell of a 3 x 2 grid."""
    with pytest.raises(
        ValueError,
        match=r"grid = 'window': the window's 300 x 200 pixels .* at 100 pixels a cell, "
        r"give a 3 x 2 grid, which the scene does not fit \(two-sources: sources\[0\]",
    ):
        open_viewer(
            "two-sources", tmp_path, None, grid="window", pixels_per_cell=100, window_size=(300, 200), panel=False
        )


def test_headless_simulations_work_before_and_after_a_viewer(still_scene, tmp_path):
    """reflow's headless EGL context is set aside while the window's context is current."""
    import reflow

    before = reflow.Simulation(16, 16)
    before.write(mass=np.ones((16, 16)))
    open_viewer(still_scene, tmp_path, None).run(frames=2)
    after = reflow.Simulation(16, 16)
    after.write(mass=np.ones((16, 16)))
    before.step(3)
    after.step(3)
    assert before.total_mass() == pytest.approx(256.0) and after.total_mass() == pytest.approx(256.0)


def test_bad_arguments_are_refused_before_a_window_opens(still_scene, tmp_path):
    with pytest.raises(ValueError, match=r"\.mp4 or \.gif"):
        Viewer(still_scene, record=tmp_path / "out.avi")
    with pytest.raises(ValueError, match="grid"):
        Viewer(still_scene, grid="elastic")
    with pytest.raises(ValueError, match="steps_per_frame"):
        Viewer(still_scene, steps_per_frame=0)
    with pytest.raises(ValueError, match=r"size = 48x32x16 is not allowed: the scene is 2D, give WxH"):
        Viewer(still_scene, size=(48, 32, 16))
    with pytest.raises(ValueError, match=r"size = '40x20' is not allowed: grid = 'window' sizes the grid"):
        Viewer(still_scene, grid="window", size=(40, 20))
    Image.new("RGB", (8, 8)).save(tmp_path / "photo.png")
    with pytest.raises(ValueError, match=r"width = 40 is not allowed: the size gives the grid, and the width"):
        Viewer(tmp_path / "photo.png", size=(30, 20), width=40)


def test_a_typed_steps_per_frame_is_bounded_by_the_slider(still_scene, tmp_path, monkeypatch):
    """Ctrl+click types any number into an ImGui slider: 20000 steps a frame had stalled the window."""
    import glfw
    from imgui_bundle import imgui

    slider, where = imgui.slider_int, {}

    def located(label, *args, **kwargs):
        changed = slider(label, *args, **kwargs)
        low, high = imgui.get_item_rect_min(), imgui.get_item_rect_max()
        where[label] = ((low.x + high.x) / 2 - 40, (low.y + high.y) / 2)  # on the slider, left of its label
        return changed

    monkeypatch.setattr(imgui, "slider_int", located)
    result = {}

    def script(v):
        yield 2
        v.on_cursor_pos(*where["steps / frame"])
        yield
        v.on_key(glfw.KEY_LEFT_CONTROL, 0, PRESS, MOD_CONTROL)  # Ctrl+click, a frame each: type a value
        yield
        v.on_mouse_button(MOUSE_LEFT, PRESS, MOD_CONTROL)
        yield
        v.on_mouse_button(MOUSE_LEFT, RELEASE, MOD_CONTROL)
        yield
        v.on_key(glfw.KEY_LEFT_CONTROL, 0, RELEASE, 0)
        yield
        v.on_key(glfw.KEY_LEFT_CONTROL, 0, PRESS, MOD_CONTROL)  # Ctrl+A: select the old value
        v.on_key(glfw.KEY_A, 0, PRESS, MOD_CONTROL)
        yield
        v.on_key(glfw.KEY_A, 0, RELEASE, MOD_CONTROL)
        v.on_key(glfw.KEY_LEFT_CONTROL, 0, RELEASE, 0)
        yield
        typed(v, "20000")
        yield
        v.on_key(glfw.KEY_ENTER, 0, PRESS, 0)
        v.on_key(glfw.KEY_ENTER, 0, RELEASE, 0)
        yield
        result["steps"] = v.steps_per_frame
        yield

    open_viewer(still_scene, tmp_path, script).run()
    assert result["steps"] == controls.STEP_LADDER[-1]
