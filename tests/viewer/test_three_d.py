"""The viewer of a 3D simulation in a real window (Xvfb when there is no display): the
ray-marched view from the orbit camera and the slices, the same pictures as sim.render()
and sim.render_slice(), driven by scripted input."""

import numpy as np
import pytest

import reflow
from reflow.viewer.app import BACKGROUND, Viewer
from reflow.viewer.controls import KEY_TAB, MOUSE_LEFT, MOUSE_RIGHT, PRESS, RELEASE
from reflow.viewer.panel import WIDTH as PANEL_WIDTH
from tests.viewer.test_viewer import typed

GRID = (20, 16, 12)
WINDOW = (PANEL_WIDTH + 320, 240)

pytestmark = pytest.mark.usefixtures("display")


def blob_simulation(ctx):
    """A red block of still fluid on the left of a box, a blue one on the right, no gravity."""
    sim = reflow.Simulation(*GRID, gravity=(0.0, 0.0, 0.0), ctx=ctx)
    mass = np.zeros(sim.shape)
    colour = np.zeros(sim.shape + (3,))
    mass[3:9, 4:12, 2:8] = mass[3:9, 4:12, 12:18] = 1.0
    colour[:, :, :10] = (1.0, 0.1, 0.1)
    colour[:, :, 10:] = (0.1, 0.2, 1.0)
    sim.write(mass=mass, colour=colour)
    sim.add_source((10.0, 14.0, 6.0), 1.5, velocity=(0.0, -0.1, 0.0), colour=(0.2, 1.0, 0.2), rate=0.05)
    return sim


def open_viewer(tmp_path, script, **kwargs):
    options = {"window_size": WINDOW, "screenshots": tmp_path, "quiet": True, "steps_per_frame": 1}
    return Viewer(simulation=blob_simulation, script=script, **{**options, **kwargs})


def picture_part(viewer, frame):
    """The frame's part inside the viewport, (H, W, 3), row 0 at the bottom."""
    vp = viewer.viewport()
    rows = slice(frame.shape[0] - int(vp.y + vp.height), frame.shape[0] - int(vp.y))
    return frame[rows, int(vp.x) : int(vp.x + vp.width)][::-1]


def flat_picture(viewer, frame):
    """The frame sampled at the centre of every cell of the flat picture: (rows, columns, 3)."""
    vp = viewer.viewport()
    width, height = viewer.picture_size()
    xs = np.floor(vp.x + (np.arange(width) + 0.5) * vp.width / width).astype(int)
    ys = np.floor(vp.y + (np.arange(height) + 0.5) * vp.height / height).astype(int)
    return frame[frame.shape[0] - 1 - ys[:, None], xs[None, :]]


def test_the_window_shows_what_sim_render_draws_from_its_camera(tmp_path):
    pictures = []

    def script(v):
        yield
        typed(v, " ")
        for mode in ("colour", "density", "speed", "pressure"):
            while v.mode != mode:
                typed(v, "v")
            typed(v, "s")
            yield
            vp = v.viewport()
            size = (int(vp.width), int(vp.height))
            rendered = v.sim.render(mode, camera=v.camera, size=size, background=BACKGROUND)
            pictures.append((mode, picture_part(v, v.last_frame), rendered))
        result["modes"] = set()
        for _ in range(8):
            typed(v, "v")
            result["modes"].add(v.mode)

    result = {}
    viewer = open_viewer(tmp_path, script)
    viewer.run()
    assert result["modes"] == {"colour", "density", "speed", "pressure"}  # no vorticity in the ray-marched view
    for mode, window, rendered in pictures:
        assert window.shape == rendered.shape
        difference = np.abs(window.astype(int) - rendered.astype(int))
        assert np.mean(difference.max(axis=-1) > 2) < 0.01, mode  # a few pixels may round another way
        assert rendered.std() > 5, mode
    colour = pictures[0][1]
    assert (colour[..., 0] > 150).any() and (colour[..., 2] > 150).any()


def test_a_drag_orbits_the_camera_and_scrolling_zooms(tmp_path):
    result = {}

    def script(v):
        yield
        result["camera"] = v.camera
        v.on_cursor_pos(100.0, 100.0)
        v.on_mouse_button(MOUSE_LEFT, PRESS, 0)
        for k in range(1, 6):
            v.on_cursor_pos(100.0 + 20.0 * k, 100.0 + 10.0 * k)
            yield
        v.on_mouse_button(MOUSE_LEFT, RELEASE, 0)
        result["orbited"] = v.camera
        v.on_cursor_pos(300.0, 50.0)  # released: moving no longer orbits
        yield
        result["released"] = v.camera
        v.on_scroll(0.0, 2.0)
        result["zoomed"] = v.camera
        v.on_mouse_button(MOUSE_RIGHT, PRESS, 0)  # no obstacle tool in 3D
        yield
        v.on_mouse_button(MOUSE_RIGHT, RELEASE, 0)
        result["obstacles"] = v.sim.obstacles.any()
        v.on_drop([str(tmp_path / "picture.png")])
        result["drop_error"] = v.panel.error
        assert v.panel.apply(viscosity=0.05, gravity=(0.0, -0.001, 0.0))
        assert v.panel.apply_emitter(0, velocity=(0.1, -0.1, 0.0))
        yield 2
        old = v.sim
        typed(v, "r")  # rebuilt by the function, with the panel's parameters
        result["reset"] = (v.sim is not old, v.sim.dimensions, v.sim.step_count, v.sim.params.viscosity)
        yield

    open_viewer(tmp_path, script).run()
    before, orbited, zoomed = result["camera"], result["orbited"], result["zoomed"]
    assert orbited.azimuth == pytest.approx(before.azimuth - 0.4 * 100.0)  # dragged right: the grid turns right
    assert orbited.elevation == pytest.approx(before.elevation + 0.4 * 50.0)  # dragged down: from higher up
    assert result["released"] == orbited
    assert zoomed.zoom == pytest.approx(orbited.zoom * 1.1**2) and zoomed.azimuth == orbited.azimuth
    assert not result["obstacles"] and "2D" in result["drop_error"]
    assert result["reset"] == (True, 3, 0, 0.05)


def test_slice_view_shows_what_render_slice_draws_and_moves(tmp_path):
    pictures = []
    result = {}

    def script(v):
        yield
        typed(v, " ")
        v.on_key(KEY_TAB, 0, PRESS, 0)  # hide the panel: the slice fills the window
        v.on_key(KEY_TAB, 0, RELEASE, 0)
        typed(v, "x")
        result["start"] = (v.slice_axis, v.slice_index)
        for keys in ("", "]]", "a", "[", "a"):
            typed(v, keys)
            typed(v, "vvv")  # vorticity, a slice's mode
            typed(v, "s")
            yield
            axis, index = v.slice_axis, v.slice_index
            rendered = v.sim.render_slice(axis, index, v.mode)
            pictures.append(((axis, index, v.mode), flat_picture(v, v.last_frame), rendered))
            while v.mode != "colour":
                typed(v, "v")
        v.on_scroll(0.0, -3.0)  # in slice view: moves the slice
        result["scrolled"] = v.slice_index
        typed(v, "x")  # back to the ray-marched view
        result["volume"] = v.slice_view

    open_viewer(tmp_path, script).run()
    assert result["start"] == ("z", 6)
    shown = [key for key, _, _ in pictures]
    assert [key[:2] for key in shown] == [("z", 6), ("z", 8), ("x", 10), ("x", 9), ("y", 8)]
    assert {key[2] for key in shown} == {"vorticity"}
    for key, window, rendered in pictures:
        assert window.shape == rendered.shape
        assert np.abs(window.astype(int) - rendered.astype(int)).max() <= 2, key
    assert result["scrolled"] == 5 and not result["volume"]


@pytest.mark.parametrize("grid", ("fixed", "window"))
def test_view_opens_a_3d_scene_at_its_size(grid, capsys):
    """`reflow view dam-break-3d`: the scene's own 3D grid (or --size WxHxD), whatever the grid mode."""
    from reflow.cli import main

    argv = ["view", "dam-break-3d", "--size", "16x12x10", "--frames", "2", "--grid", grid, "--window", "480x320"]
    assert main(argv) == 0
    assert "of dam-break-3d on 16x12x10" in capsys.readouterr().out


def test_reset_rebuilds_a_3d_scene(tmp_path):
    result = {}

    def script(v):
        yield 3
        typed(v, "r")
        result["after"] = (v.sim.step_count, v.sim.grid_size, v.panel.error)
        yield

    Viewer("dam-break-3d", size=(16, 12, 10), window_size=(480, 320), quiet=True, script=script).run()
    assert result["after"] == (0, (16, 12, 10), None)
