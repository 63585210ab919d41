"""The GLSL step against the numpy reference, cell by cell, for every option combination."""

import itertools

import numpy as np
import pytest

import reflow
from reflow.sim import Emitter, reference
from tests.conftest import random_state, sim_centres
from tests.sim.test_api import symmetric_set_up

#: These steps use stiffer pressure than the step can carry (a warning), to test the pressure terms harder.
pytestmark = pytest.mark.filterwarnings("ignore:the speed of sound")

# float32 on the GPU against float64 in numpy, after one step on O(1) values.
TOLERANCE = 1e-5

COMBINATIONS = list(itertools.product(("kernel", "cell"), ("tait", "moroz"), (1, 2), ("separate", "fused")))


@pytest.mark.parametrize("estimator,eos,radius,pipeline", COMBINATIONS)
def test_step_matches_reference(rng, estimator, eos, radius, pipeline):
    sim = reflow.Simulation(
        37,
        29,
        density_estimator=estimator,
        equation_of_state=eos,
        stencil_radius=radius,
        pipeline=pipeline,
        stiffness=0.3,
        exponent=2.0,
        viscosity=0.05,
        gravity=(0.01, -0.02),
    )
    state = random_state(sim, rng)
    velocity = reference.forces_velocity(state, sim.params)
    expected = reference.gather(state, velocity, sim.params)
    sim.step()
    got = sim.read()
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=TOLERANCE * 2)
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(got["position"] - sim_centres(sim), expected.offset, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=TOLERANCE)


@pytest.mark.parametrize("eos,pipeline", list(itertools.product(("tait", "moroz"), ("separate", "fused"))))
def test_clipped_pressure_matches_reference(rng, eos, pipeline):
    sim = reflow.Simulation(
        37, 29, equation_of_state=eos, negative_pressure="clip", stencil_radius=2, pipeline=pipeline, stiffness=0.3
    )
    state = random_state(sim, rng)
    assert (reference.equation_of_state(reference.sph_density(state, sim.params), sim.params) == 0).any()
    expected = reference.gather(state, reference.forces_velocity(state, sim.params), sim.params)
    sim.step()
    got = sim.read()
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=TOLERANCE * 2)
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)


def test_a_huge_density_keeps_its_pressure():
    """p / rho^2 in float32: rho^2 overflows from a density of 1.8e19, and had made the pressure vanish.
    Moroz's pressure grows with rho (Tait's stops at MAX_DENSITY_RATIO), so it acts at any scale."""
    sim = reflow.Simulation(16, 16, equation_of_state="moroz", stiffness=0.1, gravity=(0.0, 0.0))
    mass = np.zeros(sim.shape, np.float32)
    mass[6:10, 6:10] = 1e25
    sim.write(mass=mass)
    state = reference.State(
        np.zeros((16, 16, 2)), np.zeros((16, 16, 2)), mass.astype(float), np.zeros((16, 16, 3)), sim.obstacles
    )
    expected = reference.forces_velocity(state, sim.params)
    assert np.abs(expected).max() > 0.1
    sim.step()
    np.testing.assert_allclose(
        sim.read()["velocity"], reference.gather(state, expected, sim.params).velocity, atol=1e-5
    )


def test_density_pass_matches_reference(rng):
    sim = reflow.Simulation(23, 17, density_estimator="kernel", stencil_radius=2)
    state = random_state(sim, rng)
    sim.step()  # the density buffer now holds the density of the state before the step
    got = np.frombuffer(sim._density.read(), np.float32).reshape(sim.height, sim.width)
    np.testing.assert_allclose(got, reference.sph_density(state, sim.params), rtol=0, atol=TOLERANCE)


@pytest.mark.parametrize("r", [0.25, 0.4, 0.49])
def test_box_overlap_splits_each_box_exactly_and_mirrors_it(rng, r):
    """In float32, as the shaders compute: every box's fractions over the cells it can reach
    sum to 1 within the rounding of one subtraction, a mirrored box gets exactly the mirrored shares, and each
    piece's middle lies in its cell. Centres include exact cell faces and ties."""
    r = np.float32(r)
    reach = 1.5 - r
    centre = np.concatenate([rng.uniform(-reach, reach, 20000), [0.0, 0.5, -0.5, 0.5 - r, r - 0.5, 1.0]])
    centre = centre.astype(np.float32)
    cells = [np.float32(k) for k in range(-2, 3)]
    fractions = [reference.box_overlap(centre, k, r) for k in cells]
    total = sum(f.astype(np.float64) for f, _ in fractions)
    assert np.all(np.abs(total - 1) <= np.finfo(np.float32).eps / 4)  # s + round(1 - s)
    for k, (f, middle) in zip(cells, fractions):
        assert f.dtype == np.float32 and np.all(f >= 0) and np.all(np.abs(middle) <= 0.5)
        f_mirror, middle_mirror = reference.box_overlap(-centre, -k, r)
        assert np.array_equal(f_mirror, f) and np.array_equal(middle_mirror, -middle)


def test_reference_is_mirror_symmetric(rng):
    w, h = 40, 30
    mass, velocity = symmetric_set_up(rng, w, h)
    state = reference.State(np.zeros((h, w, 2)), velocity, mass, np.zeros((h, w, 3)), np.zeros((h, w), bool))
    params = reflow.Params()
    for _ in range(50):
        state = reference.step(state, params)
    assert np.abs(state.mass - state.mass[:, ::-1]).max() < 1e-9 * state.mass.max()


def test_sources_and_sinks_match_reference(rng):
    sim = reflow.Simulation(40, 32, stiffness=0.3, viscosity=0.05)
    state = random_state(sim, rng, fill=0.5)
    emitters = [
        (
            sim.add_source((8.0, 20.0), 3.5, velocity=(0.3, 0.1), colour=(0.0, 1.0, 0.0), density=1.2),
            reference.SOURCE_FILL,
        ),
        (
            sim.add_source((30.0, 20.0), size=(5.0, 3.0), velocity=(-0.2, 0.0), colour=(0.0, 0.0, 1.0), rate=4.0),
            reference.SOURCE_RATE,
        ),
        (sim.add_sink((20.0, 5.0), 4.0, rate=3.0), reference.SINK_RATE),
        (sim.add_sink((33.0, 28.0), size=(6.0, 4.0)), reference.SINK_DRAIN),
    ]
    change = 0.0
    for e, kind in emitters:
        covered = e.covers(sim.shape) & ~state.solid
        amount = e.density if kind == reference.SOURCE_FILL else (e.rate / covered.sum() if e.rate else 0.0)
        state, delta = reference.emit(state, kind, covered, amount, e.velocity, e.colour)
        change += delta
    expected = reference.step(state, sim.params)
    sim.step()
    got = sim.read()
    assert sim.injected_mass() - sim.removed_mass() == pytest.approx(change, abs=1e-4)
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=TOLERANCE * 2)
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=TOLERANCE)


def test_paint_matches_reference_and_keeps_the_motion_it_joins(rng):
    """Paint mixes velocity by mass where it adds mass, so a cell full already keeps its motion and a
    half-full one keeps its momentum; a source instead sets its cells' velocity."""
    sim = reflow.Simulation(32, 24)
    state = random_state(sim, rng, fill=0.9)
    position, radius, velocity = (14.0, 11.0), 6.0, (0.2, -0.1)
    added = sim.paint(position, radius, density=0.8, velocity=velocity, colour=(1.0, 0.0, 0.0))
    covered = Emitter.make("source", position, radius, None, density=0.8, dims=2).covers(sim.shape)
    expected, change = reference.emit(state, reference.PAINT_FILL, covered, 0.8, velocity, (1.0, 0.0, 0.0))
    got = sim.read()
    assert added == pytest.approx(change, rel=1e-6) and added > 0
    for field in ("mass", "velocity", "colour"):
        np.testing.assert_allclose(got[field], getattr(expected, field), rtol=0, atol=TOLERANCE, err_msg=field)
    full = covered & ~state.solid & (state.mass >= 0.8)
    assert full.any() and np.array_equal(got["velocity"][full], state.velocity.astype(np.float32)[full])
    momentum = (state.mass[..., None] * state.velocity)[covered].sum(0) + change * np.asarray(velocity)
    np.testing.assert_allclose((got["mass"][..., None] * got["velocity"])[covered].sum(0), momentum, rtol=1e-5)


def test_force_field_matches_reference(rng):
    sim = reflow.Simulation(30, 24)
    state = random_state(sim, rng)
    field = rng.uniform(-0.05, 0.05, (24, 30, 2))
    sim.set_force_field(field)
    expected = reference.step(state, sim.params, field.astype(np.float32).astype(np.float64))
    sim.step()
    np.testing.assert_allclose(sim.read()["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)
    sim.set_force_field(None)
    assert sim.force_field is None
    with pytest.raises(ValueError, match="force_field"):
        sim.set_force_field(np.zeros((24, 30)))


def test_brush_matches_reference(rng):
    sim = reflow.Simulation(30, 24)
    state = random_state(sim, rng, solid_fraction=0.0)
    brush = ((12.0, 10.0), 6.0, 0.3, (0.4, -0.2))  # centre, radius, strength, velocity
    sim.set_brush(brush[0], radius=brush[1], strength=brush[2], velocity=brush[3])
    expected = reference.step(state, sim.params, brush=brush)
    sim.step()
    np.testing.assert_allclose(sim.read()["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)


def decoded_state(sim, solid):
    """The state as the GPU holds it (after any quantisation of its storage)."""
    s = sim.read()
    f64 = lambda a: a.astype(np.float64)
    return reference.State(
        f64(s["position"] - sim_centres(sim)), f64(s["velocity"]), f64(s["mass"]), f64(s["colour"]), solid
    )


# The packed storage's resolution: offsets 0.5/32767, velocities (R/dt)/32767, colour 1/1023; the separate
# pipeline also stores the forces stage's velocities packed, which moves the boxes by as much. Offsets and
# velocities are compared weighted by mass, as the gather sums them: a cell that receives only a sliver of
# a box holds a position and velocity that so small a shift of the box moves by much more.
PACKED_TOLERANCE = {"mass": 3e-4, "offset": 3e-4, "velocity": 3e-4, "colour": 1.5e-3}


@pytest.mark.parametrize("pipeline", ("separate", "fused"))
@pytest.mark.parametrize("estimator,radius", [("kernel", 1), ("cell", 2)])
def test_packed_storage_matches_reference(rng, pipeline, estimator, radius):
    sim = reflow.Simulation(
        37,
        29,
        storage="packed",
        pipeline=pipeline,
        density_estimator=estimator,
        stencil_radius=radius,
        stiffness=0.3,
        viscosity=0.05,
    )
    state = decoded_state(sim, random_state(sim, rng).solid)
    expected = reference.step(state, sim.params)
    sim.step()
    got = sim.read()
    tol = PACKED_TOLERANCE
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=tol["mass"])
    weight = got["mass"][..., None]
    offset = got["position"] - sim_centres(sim)
    np.testing.assert_allclose(weight * offset, weight * expected.offset, rtol=0, atol=tol["offset"])
    np.testing.assert_allclose(weight * got["velocity"], weight * expected.velocity, rtol=0, atol=tol["velocity"])
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=tol["colour"])
