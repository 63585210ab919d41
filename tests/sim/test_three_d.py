"""3D: the same passes on voxel grids against the numpy reference, conservation, and the
agreement of a 2D flow with the same flow extruded in depth."""

import itertools

import numpy as np
import pytest

import reflow
from reflow.sim import reference
from tests.conftest import random_state, sim_centres
from tests.sim.test_reference import PACKED_TOLERANCE, decoded_state

#: These steps use stiffer pressure than the step can carry (a warning), to test the pressure terms harder.
pytestmark = pytest.mark.filterwarnings("ignore:the speed of sound")

# float32 on the GPU against float64 in numpy after one step: up to 125 neighbours add up
# (25 in 2D, where the tolerance is 1e-5).
TOLERANCE = 3e-5
# the packed storage's quantisation (see test_reference.py), from up to 27 neighbours rather than 9
PACKED_TOLERANCE_3D = {name: 2 * value for name, value in PACKED_TOLERANCE.items()}


def assert_matches(sim, expected, tolerance):
    got = sim.read()
    fields = ("mass", "offset", "velocity", "colour")
    tol = tolerance if isinstance(tolerance, dict) else dict.fromkeys(fields, tolerance)
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=2 * tol["mass"])
    np.testing.assert_allclose(got["position"] - sim_centres(sim), expected.offset, rtol=0, atol=tol["offset"])
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=tol["velocity"])
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=tol["colour"])


@pytest.mark.parametrize("estimator,eos,radius", list(itertools.product(("kernel", "cell"), ("tait", "moroz"), (1, 2))))
def test_step_matches_reference(rng, estimator, eos, radius):
    sim = reflow.Simulation(
        13,
        11,
        9,
        density_estimator=estimator,
        equation_of_state=eos,
        stencil_radius=radius,
        stiffness=0.3,
        exponent=2.0,
        viscosity=0.05,
        gravity=(0.01, -0.02, 0.005),
    )
    state = random_state(sim, rng)
    expected = reference.step(state, sim.params)
    sim.step()
    assert_matches(sim, expected, TOLERANCE)


def test_packed_storage_matches_reference(rng):
    sim = reflow.Simulation(13, 11, 9, storage="packed", stiffness=0.3, viscosity=0.05)
    state = decoded_state(sim, random_state(sim, rng).solid)
    expected = reference.step(state, sim.params)
    sim.step()
    assert_matches(sim, expected, PACKED_TOLERANCE_3D)


def test_force_field_brush_and_emitters_match_reference(rng):
    sim = reflow.Simulation(14, 12, 10)
    state = random_state(sim, rng, solid_fraction=0.0)
    field = rng.uniform(-0.01, 0.01, sim.shape + (3,))
    brush = ((6.0, 5.0, 4.0), 3.0, 0.3, (0.2, -0.1, 0.3))
    sim.set_force_field(field)
    sim.set_brush(brush[0], radius=brush[1], strength=brush[2], velocity=brush[3])
    expected = reference.step(state, sim.params, field.astype(np.float32).astype(np.float64), brush=brush)
    sim.step()
    assert_matches(sim, expected, TOLERANCE)

    sim.set_force_field(None)
    sim.set_brush(None)
    state = random_state(sim, rng, solid_fraction=0.05)
    source = sim.add_source((4.0, 5.0, 6.0), 2.5, velocity=(0.1, 0.0, -0.2), colour=(1.0, 0.0, 0.0), rate=3.0)
    sink = sim.add_sink((10.0, 6.0, 3.0), size=(3.0, 4.0, 2.0))
    change, before = 0.0, sim.injected_mass() - sim.removed_mass()
    for e in (source, sink):
        kind, amount = e.pass_kind(int((e.covers(sim.shape) & ~state.solid).sum()))
        state, delta = reference.emit(state, kind, e.covers(sim.shape), amount, e.velocity, e.colour)
        change += delta
    expected = reference.step(state, sim.params)
    sim.step()
    assert_matches(sim, expected, TOLERANCE)
    assert sim.injected_mass() - sim.removed_mass() - before == pytest.approx(change, rel=1e-6)


@pytest.mark.parametrize("storage", ("fp32", "packed"))
def test_closed_box_conserves_mass(rng, storage):
    """The issue's target: drift < 1e-5 relative over 2000 steps."""
    sim = reflow.Simulation(12, 10, 8, storage=storage, gravity=(0.0, -0.01, 0.0))
    random_state(sim, rng, fill=0.6, speed=0.3)
    before = sim.total_mass()
    sim.step(2000)
    assert abs(sim.total_mass() - before) / before < 1e-5


def test_extruded_flow_agrees_with_2d(rng):
    """A 2D flow with no z motion, extruded to a depth of one voxel (walls in front and behind), steps like the 2D flow.
    The 3D kernel's normalisation is 3 / (2h) times the 2D one, so the two agree at h = 1.5 (the 3x3 stencil's
    default), with either density estimator; this test uses the cell estimator and Moroz's equation. Two steps: this
    random state is chaotic, a difference of 1e-6 grows about 2.5 times a step, so after ten steps the two agree
    only where the renderer rounds the 2D and 3D arithmetic alike (llvmpipe does, NVIDIA's compiler does not)."""
    params = {"density_estimator": "cell", "equation_of_state": "moroz", "stiffness": 0.3, "viscosity": 0.05}
    flat = reflow.Simulation(20, 16, **params)
    state = random_state(flat, rng, solid_fraction=0.05)
    deep = reflow.Simulation(20, 16, 1, **params)
    deep.set_obstacles(state.solid[None])
    zeros = np.zeros(flat.shape + (1,))
    deep.write(
        mass=state.mass[None],
        velocity=np.concatenate([state.velocity, zeros], axis=-1)[None],
        colour=state.colour[None],
        position=sim_centres(deep) + np.concatenate([state.offset, zeros], axis=-1)[None],
    )
    flat.step(2)
    deep.step(2)
    a, b = flat.read(), deep.read()
    np.testing.assert_allclose(b["mass"][0], a["mass"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(b["velocity"][0, ..., :2], a["velocity"], rtol=0, atol=1e-5)
    assert np.abs(b["velocity"][..., 2]).max() == 0.0


def test_diagnostics_in_3d(rng):
    sim = reflow.Simulation(10, 9, 8)
    state = random_state(sim, rng)
    d = sim.diagnostics()
    m = state.mass
    assert d["mass"] == pytest.approx(m.sum(), rel=1e-6)
    assert len(d["momentum"]) == 3
    np.testing.assert_allclose(d["momentum"], (m[..., None] * state.velocity).sum(axis=(0, 1, 2)), rtol=1e-5)
    assert d["filled_fraction"] == pytest.approx((m > 0).mean())


@pytest.mark.parametrize(
    "call,field",
    [
        (lambda: reflow.Simulation(8, 8, 0), "depth"),
        (lambda: reflow.Simulation(8, 8, 8, pipeline="fused"), "pipeline"),
        (lambda: reflow.Simulation(8, 8, 8).set_obstacles(np.zeros((8, 8), bool)), "mask"),
        (lambda: reflow.Simulation(8, 8, 8).write(mass=np.ones((8, 8))), "mass"),
        (lambda: reflow.Simulation(8, 8, 8).add_source((4.0, 4.0), 2.0), "position"),
        (lambda: reflow.Simulation(8, 8, 8).add_source((4.0, 4.0, 4.0), size=(2.0, 2.0)), "size"),
        (lambda: reflow.Simulation(8, 8, gravity=(0.0, -0.01, 0.0)), "gravity"),
    ],
)
def test_bad_3d_input_names_the_field(call, field):
    with pytest.raises(ValueError, match=field):
        call()


def test_a_source_whose_sphere_passes_through_voxel_centres_injects_its_rate(rng):
    """The host divides a source's rate between the cells it counts; the shader must count the
    same cells, boundary ones included (a dot() fused differently had added one voxel too many)."""
    sim = reflow.Simulation(16, 16, 16)
    for _ in range(40):
        centre = rng.uniform(5, 11, 3).astype(np.float32)
        rel = (np.floor(centre) + rng.integers(-3, 4, 3)).astype(np.float32) + np.float32(0.5) - centre
        squared = rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2]  # float32, in order
        source = sim.add_source(tuple(map(float, centre)), float(np.sqrt(squared)), rate=1.0)
        before = sim.injected_mass()
        sim.step()
        assert sim.injected_mass() - before == pytest.approx(1.0, abs=1e-6)
        sim.remove_emitter(source)
