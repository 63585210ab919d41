"""3D pictures: the ray-marched view (what it must show, wherever the camera is) and the
slices (against the 2D picture of the same plane and the numpy twins of their fields)."""

import numpy as np
import pytest

import reflow
from reflow.render import Camera, fields, shading
from reflow.render.shading import RENDER_MODES
from tests.conftest import random_state
from tests.render.test_fields import assert_pixels_match, expected_pixels

FRONT = Camera(azimuth=0.0, elevation=0.0)
BEHIND = Camera(azimuth=180.0, elevation=0.0)


def filled(sim, colour=(0.9, 0.5, 0.1), where=None):
    """Fluid at rest (Params.rest_mass a cell: the rest density) of ``colour`` in the cells ``where`` (default: all)."""
    where = np.ones(sim.shape, bool) if where is None else where
    paint = np.zeros(sim.shape + (3,))
    paint[where] = colour
    sim.write(mass=np.where(where, sim.params.rest_mass, 0.0), colour=paint)


def test_an_empty_box_shows_only_the_background():
    sim = reflow.Simulation(12, 10, 8)
    background = (0.2, 0.4, 0.6)
    for camera in (None, FRONT, Camera(azimuth=-135.0, elevation=60.0, zoom=3.0)):
        image = sim.render(camera=camera, size=(40, 30), background=background)
        assert image.shape == (30, 40, 3) and image.dtype == np.uint8
        assert np.all(image == np.round(np.array(background) * 255).astype(np.uint8))


@pytest.mark.parametrize("storage", ["fp32", "packed"])
def test_a_full_box_shows_the_fluid_colour_in_the_middle(storage):
    sim = reflow.Simulation(10, 8, 16, storage=storage)
    dye = np.array((0.9, 0.5, 0.1))
    filled(sim, dye)
    for camera in (FRONT, BEHIND, Camera(azimuth=90.0, elevation=45.0)):
        image = sim.render(camera=camera, size=(31, 21), background=(0.0, 0.0, 1.0))
        middle = image[10, 15].astype(float) / 255.0
        # the surface, lit nearly head on, lets a little of the light through to the unlit interior
        np.testing.assert_allclose(middle, dye, atol=0.08)
        assert image[0, 0, 2] == 255  # the corner misses the box


def test_left_is_left_from_the_front_and_right_from_behind():
    sim = reflow.Simulation(24, 12, 12)
    blob = np.zeros(sim.shape, bool)
    blob[4:8, 4:8, 2:6] = True  # [z, y, x]: small x, the grid's left
    filled(sim, (1.0, 0.0, 0.0), blob)
    for camera, left in ((FRONT, True), (BEHIND, False)):
        image = sim.render(camera=camera, size=(64, 48))
        red = image[..., 0] > 60
        columns = np.nonzero(red.any(axis=0))[0]
        assert columns.size > 2
        assert (columns.max() < 32) if left else (columns.min() >= 32)


def test_up_is_up_and_origin_upper_flips_the_rows():
    sim = reflow.Simulation(12, 24, 12)
    top = np.zeros(sim.shape, bool)
    top[:, 18:22, :] = True
    filled(sim, (0.0, 1.0, 0.0), top)
    image = sim.render(camera=FRONT, size=(32, 48))
    rows = np.nonzero((image[..., 1] > 60).any(axis=1))[0]
    assert rows.min() > 24  # row 0 at the bottom
    assert np.array_equal(sim.render(camera=FRONT, size=(32, 48), origin="upper"), image[::-1])


def test_obstacles_are_grey_and_hide_what_is_behind_them():
    sim = reflow.Simulation(12, 12, 12)
    wall = np.zeros(sim.shape, bool)
    wall[8:10] = True  # a wall across z, in front of the fluid at the back
    sim.set_obstacles(wall)
    back = np.zeros(sim.shape, bool)
    back[:6] = True
    filled(sim, (1.0, 0.0, 0.0), back)
    grey = sim.render(camera=FRONT, size=(21, 21))[10, 10].astype(int)
    assert grey.max() - grey.min() < 20 and 40 < grey.mean() < 120
    red = sim.render(camera=BEHIND, size=(21, 21))[10, 10].astype(int)
    assert red[0] > 200 and red[1] < 20


def test_modes_and_opacity():
    sim = reflow.Simulation(8, 8, 8)
    filled(sim)
    speed = sim.render("speed", camera=FRONT, size=(9, 9))
    assert np.abs(speed[4, 4] - expected_pixels(0.0, "inferno")).max() <= 1  # at rest: the bottom of the map
    dense = sim.render("density", camera=FRONT, size=(9, 9), scale=sim.params.rest_density)
    assert dense[4, 4, 0] > 200 and dense[4, 4, 2] > 100  # the top of inferno, a pale yellow
    faint = sim.render(camera=FRONT, size=(9, 9), opacity=0.01)[4, 4].astype(int)
    assert faint.max() < 0.15 * 255  # eight cells at 1 % each


@pytest.mark.parametrize(
    "field,value,allowed",
    [
        ("azimuth", 400.0, "[-360, 360]"),
        ("elevation", 90.0, "[-89, 89]"),
        ("elevation", float("nan"), "finite"),
        ("zoom", 0.0, "[0.001, 100]"),
        ("field_of_view", 150, "[1, 120]"),
        ("target", (1.0, 2.0), "3 numbers"),
        ("azimuth", "left", "real number"),
    ],
)
def test_camera_errors_name_the_field_the_value_and_the_range(field, value, allowed):
    with pytest.raises(ValueError) as error:
        Camera(**{field: value})
    message = str(error.value)
    assert message.startswith(f"{field} = {value!r} is not allowed") and allowed in message


def test_camera_target_error_names_the_element():
    with pytest.raises(ValueError, match=r"target\[2\] = inf is not allowed"):
        Camera(target=(1.0, 2.0, float("inf")))


@pytest.mark.parametrize(
    "call,name",
    [
        (lambda s: s.render("vorticity"), "mode"),
        (lambda s: s.render(size=(0, 10)), "size[0]"),
        (lambda s: s.render(size=(10.5, 10)), "size"),
        (lambda s: s.render(camera="front"), "camera"),
        (lambda s: s.render(background=(1.0, 0.0, 2.0)), "background[2]"),
        (lambda s: s.render(opacity=0.0), "opacity"),
        (lambda s: s.render(origin="top"), "origin"),
        (lambda s: s.render_slice("w", 0), "axis"),
        (lambda s: s.render_slice("y", 6), "index (of axis y)"),
        (lambda s: s.render_slice("z", -1), "index (of axis z)"),
        (lambda s: s.render_slice("z", 1.0), "index (of axis z)"),
        (lambda s: s.render_slice("x", 0, "curl"), "mode"),
    ],
)
def test_bad_3d_render_arguments_are_named(call, name):
    sim = reflow.Simulation(4, 6, 5)
    with pytest.raises(ValueError) as error:
        call(sim)
    assert str(error.value).startswith(f"{name} = ")


@pytest.mark.parametrize(
    "call,name",
    [
        (lambda s: s.render(camera=FRONT), "camera"),
        (lambda s: s.render(size=(8, 8)), "size"),
        (lambda s: s.render(opacity=2.0), "opacity"),
        (lambda s: s.render_slice("z", 0), "axis"),
    ],
)
def test_2d_pictures_take_no_camera_or_slice(call, name):
    with pytest.raises(ValueError) as error:
        call(reflow.Simulation(8, 6))
    assert str(error.value).startswith(f"{name} = ") and "3D" in str(error.value)


@pytest.mark.parametrize("storage", ["fp32", "packed"])
def test_a_slice_of_a_one_cell_deep_grid_is_the_2d_picture(rng, storage):
    """Same state, same shading: the cell estimator sees the same density in both."""
    w, h = 19, 13
    flat = reflow.Simulation(w, h, density_estimator="cell", storage=storage)
    deep = reflow.Simulation(w, h, 1, density_estimator="cell", storage=storage)
    random_state(flat, rng, fill=0.6, solid_fraction=0.1)
    state = flat.read()
    deep.set_obstacles(flat.obstacles[None])
    velocity = np.concatenate([state["velocity"], np.zeros((h, w, 1))], axis=-1)
    position = np.concatenate([state["position"], np.full((h, w, 1), 0.5)], axis=-1)
    deep.write(mass=state["mass"][None], colour=state["colour"][None], velocity=velocity[None], position=position[None])
    for mode in RENDER_MODES:
        picture = flat.render(mode)
        assert np.array_equal(deep.render_slice("z", 0, mode), picture), mode
        assert np.array_equal(deep.render_slice("z", 0, mode, origin="upper"), picture[::-1]), mode


def test_slice_pictures_are_the_planes_of_the_fields(rng):
    """Each axis's plane in the picture's order, its vorticity the curl's component along the
    axis, its pressure from the 3D density sum."""
    sim = reflow.Simulation(11, 9, 7)
    random_state(sim, rng, fill=0.7, solid_fraction=0.1)
    state = sim.read()
    pressure = fields.pressure(state, sim.params)
    pressure_scale = float(pressure.max())
    for axis, index in (("x", 3), ("y", 0), ("z", 6)):
        fluid = fields.plane(state["mass"], axis, index) > 0
        solid = fields.plane(sim.obstacles, axis, index)
        size = shading.slice_size(sim.grid_size, axis)
        colour = sim.render_slice(axis, index)
        assert colour.shape == (size[1], size[0], 3)
        fill = np.clip(fields.plane(state["mass"], axis, index) / sim.params.rest_mass, 0.0, 1.0)
        dye = np.round(fields.plane(state["colour"], axis, index) * fill[..., None] * 255.0)
        assert np.abs(colour[~solid] - dye[~solid]).max() <= 1
        assert np.all(colour[solid] == colour[solid][0]) and solid.any()
        vorticity = fields.slice_vorticity(state, axis, index)
        picture = sim.render_slice(axis, index, "vorticity", scale=0.5)
        assert_pixels_match(picture, 0.5 + 0.5 * vorticity / 0.5, "coolwarm", fluid)
        picture = sim.render_slice(axis, index, "pressure", scale=pressure_scale)
        assert_pixels_match(picture, fields.plane(pressure, axis, index) / pressure_scale, "inferno", fluid)
        assert np.all(picture[~fluid & ~solid] == 0)


def test_slice_vorticity_of_a_solid_body_rotation_about_each_axis():
    """Rotation at omega about an axis has curl 2 omega along it, counter-clockwise as each
    slice shows it."""
    d = h = w = 9
    zs, ys, xs = np.mgrid[0:d, 0:h, 0:w] + 0.5 - 4.5
    omega = 0.02
    rotations = {"x": (0 * xs, -zs, ys), "y": (zs, 0 * xs, -xs), "z": (-ys, xs, 0 * xs)}
    for axis, components in rotations.items():
        state = {"mass": np.ones((d, h, w)), "velocity": omega * np.stack(components, axis=-1)}
        np.testing.assert_allclose(fields.slice_vorticity(state, axis, 4), 2 * omega, rtol=1e-12)


@pytest.mark.parametrize(
    "axis,index,message",
    [
        ("z", -1, r"index \(of axis z\) = -1 is not allowed: must be an integer in \[0, 3\]"),
        ("x", 6, r"index \(of axis x\) = 6 is not allowed: must be an integer in \[0, 5\]"),
        ("y", True, r"index \(of axis y\) = True is not allowed"),
        ("w", 0, r"axis = 'w' is not allowed"),
    ],
)
def test_a_plane_outside_the_grid_is_refused_as_render_slice_refuses_it(axis, index, message):
    values = np.zeros((4, 5, 6))  # [z, y, x]
    with pytest.raises(ValueError, match=message):
        fields.plane(values, axis, index)
    assert fields.plane(values, "y", 4).shape == (4, 6)
