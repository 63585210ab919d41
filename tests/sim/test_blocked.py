"""The "blocked" pipeline (two steps a dispatch): each of its steps against the numpy
reference, odd step counts, sources and sinks between steps, and what it refuses."""

import numpy as np
import pytest

import reflow
from reflow.sim import reference
from reflow.sim.simulation import STEPS_PER_DISPATCH
from tests.conftest import random_state, sim_centres
from tests.sim.test_reference import PACKED_TOLERANCE, TOLERANCE, decoded_state

#: These steps use stiffer pressure than the step can carry (a warning), to test the pressure terms harder.
pytestmark = pytest.mark.filterwarnings("ignore:the speed of sound")

SETTINGS = {"stiffness": 0.3, "exponent": 2.0, "viscosity": 0.05, "gravity": (0.01, -0.02)}
CASES = [
    ("kernel", "tait", "fp32"),
    ("cell", "moroz", "fp32"),
    ("kernel", "tait", "packed"),
    ("cell", "moroz", "packed"),
]


def blocked(width, height, estimator="kernel", eos="tait", storage="fp32"):
    return reflow.Simulation(
        width,
        height,
        pipeline="blocked",
        density_estimator=estimator,
        equation_of_state=eos,
        storage=storage,
        **SETTINGS,
    )


def assert_matches(got, expected, sim, storage):
    tol = PACKED_TOLERANCE if storage == "packed" else dict.fromkeys(("offset", "velocity", "colour"), TOLERANCE)
    mass = PACKED_TOLERANCE["mass"] if storage == "packed" else 2 * TOLERANCE
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=mass)
    np.testing.assert_allclose(got["position"] - sim_centres(sim), expected.offset, rtol=0, atol=tol["offset"])
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=tol["velocity"])
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=tol["colour"])


@pytest.mark.parametrize("estimator,eos,storage", CASES)
def test_both_steps_of_a_dispatch_match_the_reference(rng, estimator, eos, storage):
    """A grid of 3 x 2 tiles, so that the halo crosses tile edges and the grid's walls. The
    second step is checked against the reference stepped from the GPU's own first step (the
    dispatch keeps its first step as storage would), so each step is held to the one-step
    tolerance."""
    first = blocked(37, 29, estimator, eos, storage)
    state = decoded_state(first, random_state(first, rng).solid)
    both = reflow.Simulation.from_snapshot(first.snapshot())
    first.step(1)
    assert_matches(first.read(), reference.step(state, first.params), first, storage)
    both.step(STEPS_PER_DISPATCH["blocked"])  # one dispatch
    assert both.step_count == 2
    assert_matches(both.read(), reference.step(decoded_state(first, state.solid), both.params), both, storage)


@pytest.mark.parametrize("storage", ["fp32", "packed"])
def test_the_steps_are_the_fused_pipelines_however_they_are_split(rng, storage):
    """n = 2k + 1: k dispatches of two steps and one of one, the fused pipeline's steps bit for
    bit; so a run split at an odd step, or restarted there from a checkpoint, is the same run."""
    sim = blocked(40, 35, storage=storage)
    random_state(sim, rng)
    fused = reflow.Simulation.from_snapshot(sim.snapshot())
    fused.set_params(pipeline="fused")
    split = reflow.Simulation.from_snapshot(sim.snapshot())
    sim.step(5)
    fused.step(5)
    split.step(1)
    restarted = reflow.Simulation.from_snapshot(split.snapshot())
    restarted.step(4)
    assert sim.step_count == 5 and sim.time == pytest.approx(5 * sim.params.dt)
    expected = sim.read()
    for other in (fused, restarted):
        got = other.read()
        for name in ("mass", "velocity", "position", "colour"):
            np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


def test_sources_and_sinks_act_between_every_two_steps(rng):
    """With emitters the blocked pipeline steps one step a dispatch, so they act as in the fused one."""
    sims = [blocked(48, 40)]
    random_state(sims[0], rng, fill=0.4)
    sims.append(reflow.Simulation.from_snapshot(sims[0].snapshot()))
    sims[1].set_params(pipeline="fused")
    for sim in sims:
        sim.add_source((10.0, 20.0), 3.0, velocity=(0.4, 0.1), colour=(0.0, 1.0, 0.0))
        sim.add_sink((38.0, 8.0), size=(6.0, 4.0), rate=1.0)
        sim.step(6)
    (got, injected, removed), (expected, injected_fused, removed_fused) = (
        (s.read(), s.injected_mass(), s.removed_mass()) for s in sims
    )
    assert injected > 0 and removed > 0
    assert injected == pytest.approx(injected_fused, rel=1e-6) and removed == pytest.approx(removed_fused, rel=1e-6)
    np.testing.assert_allclose(got["mass"], expected["mass"], rtol=0, atol=2 * TOLERANCE)
    np.testing.assert_allclose(got["velocity"], expected["velocity"], rtol=0, atol=TOLERANCE)


def test_memory_traffic_halves_without_emitters():
    sim = blocked(16, 16)
    assert sim.bytes_per_cell_step() == 34  # fused's 68 once every two steps
    sim.add_source((8.0, 8.0), 2.0)
    assert sim.bytes_per_cell_step() == 68
    assert blocked(16, 16, storage="packed").bytes_per_cell_step() == 16


def test_stencil_radius_2_is_refused():
    with pytest.raises(ValueError, match=r"stencil_radius = 2 is not allowed: pipeline = 'blocked' allows only 1"):
        reflow.Params(pipeline="blocked", stencil_radius=2)
    sim = reflow.Simulation(16, 16, stencil_radius=2)
    with pytest.raises(ValueError, match="stencil_radius = 2"):
        sim.set_params(pipeline="blocked")
    assert sim.params.pipeline == "separate"
