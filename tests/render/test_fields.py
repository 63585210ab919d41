"""The derived fields in numpy, and the shader's vorticity and pressure pictures against them."""

import itertools

import numpy as np
import pytest

import reflow
from reflow.render import fields
from reflow.render.colormap import COLORMAP_NAMES, colormap
from tests.conftest import random_state


def expected_pixels(t, name):
    """The shader's pixels for colour-map coordinates ``t``, by the numpy twin."""
    return np.round(np.clip(colormap(name, t), 0.0, 1.0) * 255.0)


def assert_pixels_match(image, t, name, where):
    """Pixels within one level of the twin's wherever ``where``, black elsewhere except in obstacles."""
    difference = np.abs(image.astype(float) - expected_pixels(t, name))
    assert difference[where].max() <= 1.0


def rotation(w, h, centre, omega, core):
    """Velocity of a Gaussian vortex: angular velocity ``omega`` at ``centre``, fading over ``core`` cells."""
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    rx, ry = xs - centre[0], ys - centre[1]
    fade = omega * np.exp(-(rx**2 + ry**2) / core**2)
    return np.stack([-ry * fade, rx * fade], axis=-1)


def test_solid_body_rotation_has_vorticity_twice_its_angular_velocity():
    """Linear velocity: central and one-sided differences are both exact, at walls, at the free
    surface and around holes alike."""
    h, w = 14, 20
    ys, xs = np.mgrid[0:h, 0:w] + 0.5
    mass = np.ones((h, w))
    mass[5:8, 6:9] = 0.0  # a hole: its rim uses one-sided differences
    mass[12:, :] = 0.0
    mass[3, 15] = 0.0
    omega = 0.03
    velocity = np.stack([-omega * (ys - 7), omega * (xs - 10)], axis=-1)
    state = {"mass": mass, "velocity": velocity * (mass > 0)[..., None]}
    got = fields.vorticity(state)
    np.testing.assert_allclose(got[mass > 0], 2 * omega, rtol=1e-12)
    assert np.all(got[mass == 0] == 0)


def test_an_isolated_cell_has_no_vorticity():
    mass = np.zeros((5, 5))
    mass[2, 2] = 1.0
    velocity = np.zeros((5, 5, 2))
    velocity[2, 2] = (0.3, -0.2)
    assert np.all(fields.vorticity({"mass": mass, "velocity": velocity}) == 0)


def test_vortex_pair_sign_and_place():
    """A counter-clockwise vortex on the left (red) and a clockwise one on the right (blue)."""
    w, h = 48, 24
    sim = reflow.Simulation(w, h)
    velocity = rotation(w, h, (12.5, 12.5), 0.04, 4.0) + rotation(w, h, (36.5, 12.5), -0.04, 4.0)  # cell centres
    sim.write(mass=np.ones((h, w)), velocity=velocity)
    state = sim.read()
    curl = fields.vorticity(state)
    assert np.unravel_index(np.argmax(curl), curl.shape) == (12, 12)  # [y, x]
    assert np.unravel_index(np.argmin(curl), curl.shape) == (12, 36)
    # 2 omega, as the central difference over one cell sees it: d(x exp(-x^2/c^2))/dx ~ exp(-1/c^2)
    at_centre = 2 * 0.04 * np.exp(-1 / 4.0**2)
    assert curl[12, 12] == pytest.approx(at_centre, rel=1e-5) and curl[12, 36] == pytest.approx(-at_centre, rel=1e-5)
    scale = 0.1
    image = sim.render("vorticity", scale=scale)
    red, blue = image[12, 12].astype(int), image[12, 36].astype(int)
    assert red[0] > red[2] + 100 and blue[2] > blue[0] + 100
    centre = expected_pixels(0.5, "coolwarm")
    assert np.abs(image[2, 24] - centre).max() <= 1  # far from both: no rotation, the middle of the map
    assert_pixels_match(image, 0.5 + 0.5 * curl / scale, "coolwarm", np.ones((h, w), bool))


@pytest.mark.parametrize("name", COLORMAP_NAMES)
def test_vorticity_picture_matches_the_field(rng, name):
    """Random fluid with holes and obstacles: every fallback of the differences is taken."""
    sim = reflow.Simulation(31, 23)
    random_state(sim, rng, fill=0.6, solid_fraction=0.1)
    sim.step(2)
    state = sim.read()
    image = sim.render("vorticity", colormap=name, scale=0.5)
    fluid = state["mass"] > 0
    assert_pixels_match(image, 0.5 + 0.5 * fields.vorticity(state) / 0.5, name, fluid)
    assert np.all(image[~fluid & ~sim.obstacles] == 0)


@pytest.mark.parametrize("estimator,eos,radius", list(itertools.product(("kernel", "cell"), ("tait", "moroz"), (1, 2))))
def test_pressure_picture_matches_the_field(rng, estimator, eos, radius):
    """The shader's density sum is redone from the current state, not read from the stale buffer."""
    sim = reflow.Simulation(29, 21, density_estimator=estimator, equation_of_state=eos, stencil_radius=radius)
    random_state(sim, rng)
    sim.step(3)
    state = sim.read()
    pressure = fields.pressure(state, sim.params)
    fluid = state["mass"] > 0
    scale = float(pressure.max())
    image = sim.render("pressure", scale=scale)
    assert_pixels_match(image, pressure / scale, "inferno", fluid)
    default = sim.render("pressure")
    assert_pixels_match(default, pressure / sim.default_render_scale("pressure"), "inferno", fluid)


def test_hydrostatic_column_has_pressure_increasing_with_depth():
    h, w = 40, 12
    sim = reflow.Simulation(w, h, gravity=(0.0, -0.01), viscosity=0.2)
    mass = np.zeros((h, w))
    mass[:24] = 1.0
    sim.write(mass=mass)
    sim.step(1000)  # settles to speeds small against max_speed
    state = sim.read()
    pressure = fields.pressure(state, sim.params)
    full = np.flatnonzero((state["mass"] > 0).all(axis=1))
    assert full[0] == 0 and np.array_equal(full, np.arange(len(full))) and len(full) >= 8
    rows = pressure[full].mean(axis=1)
    depth = full[-1] - full
    slope = np.polyfit(depth, rows, 1)[0]
    assert slope > 0.5 * sim.params.rest_density * 0.01  # hydrostatic: dp/d(depth) ~ rho g
    thirds = np.array_split(rows, 3)
    assert thirds[0].mean() > thirds[1].mean() > thirds[2].mean()
    scale = float(pressure.max())
    image = sim.render("pressure", scale=scale)
    assert_pixels_match(image, pressure / scale, "inferno", state["mass"] > 0)
    brightness = image[full].astype(float).sum(axis=(1, 2))
    assert brightness[: len(full) // 3].mean() > brightness[-len(full) // 3 :].mean()


def test_density_and_speed_are_zero_without_fluid(rng):
    sim = reflow.Simulation(17, 13, stencil_radius=2)
    random_state(sim, rng, fill=0.5)
    state = sim.read()
    fluid = state["mass"] > 0
    for name in ("density", "pressure", "vorticity", "speed"):
        value = fields.compute(state, [name], sim.params, sim.obstacles)[name]
        assert value.shape == (13, 17) and np.all(value[~fluid] == 0)
    derived = fields.compute(state, ("speed", "solid", "mass"), sim.params, sim.obstacles)
    np.testing.assert_allclose(derived["speed"][fluid], np.linalg.norm(state["velocity"], axis=-1)[fluid], rtol=1e-6)
    np.testing.assert_array_equal(derived["solid"], sim.obstacles)
    assert derived["mass"] is state["mass"]


@pytest.mark.parametrize(
    "names,shown",
    [("curl", "'curl'"), (("mass", "mass"), "('mass', 'mass')"), ((), "()"), (["mass", "Pressure"], "'Pressure'")],
)
def test_bad_field_names_are_named(names, shown):
    with pytest.raises(ValueError) as error:
        fields.field_names(names)
    message = str(error.value)
    assert message.startswith(f"fields = {shown} is not allowed")
    if "once" not in message:
        assert "mass, velocity, colour, position, density, pressure, vorticity, speed, solid" in message


def test_fluid_at_rest_draws_full_and_at_the_rest_density():
    """A cell of Params.rest_mass is full: its dye at full strength, its density the rest density
    (the middle of the default density map, which tops at twice it)."""
    for estimator in ("kernel", "cell"):
        sim = reflow.Simulation(12, 8, density_estimator=estimator)
        sim.write(mass=np.full(sim.shape, sim.params.rest_mass), colour=np.ones(sim.shape + (3,)))
        assert (sim.render("colour") >= 254).all(), estimator
        expected = np.round(colormap("inferno", 0.5) * 255)
        assert np.abs(sim.render("density")[4, 6] - expected).max() <= 1, estimator
