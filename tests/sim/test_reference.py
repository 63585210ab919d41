"""The GLSL step against the numpy reference, cell by cell, for every option combination."""

import itertools

import numpy as np
import pytest

import reflow
from reflow.sim import reference
from tests.conftest import random_state, sim_centres
from tests.sim.test_api import symmetric_set_up

# float32 on the GPU against float64 in numpy, after one step on O(1) values.
TOLERANCE = 1e-5

COMBINATIONS = list(itertools.product(("kernel", "cell"), ("tait", "moroz"), (1, 2)))


@pytest.mark.parametrize("estimator,eos,radius", COMBINATIONS)
def test_step_matches_reference(rng, estimator, eos, radius):
    sim = reflow.Simulation(
        37, 29, density_estimator=estimator, equation_of_state=eos, stencil_radius=radius,
        stiffness=0.3, exponent=2.0, viscosity=0.05, gravity=(0.01, -0.02),
    )
    state = random_state(sim, rng)
    velocity = reference.forces(state, sim.params)
    expected = reference.reintegrate(state, velocity, sim.params)
    sim.step()
    got = sim.read()
    np.testing.assert_allclose(got["mass"], expected.mass, rtol=0, atol=TOLERANCE * 2)
    np.testing.assert_allclose(got["velocity"], expected.velocity, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(got["position"] - sim_centres(sim), expected.offset, rtol=0, atol=TOLERANCE)
    np.testing.assert_allclose(got["colour"], expected.colour, rtol=0, atol=TOLERANCE)


def test_density_pass_matches_reference(rng):
    sim = reflow.Simulation(23, 17, density_estimator="kernel", stencil_radius=2)
    state = random_state(sim, rng)
    sim.step()  # the density buffer now holds the density of the state before the step
    got = np.frombuffer(sim._density.read(), np.float32).reshape(sim.height, sim.width)
    np.testing.assert_allclose(got, reference.density(state, sim.params), rtol=0, atol=TOLERANCE)


def test_reference_is_mirror_symmetric(rng):
    w, h = 40, 30
    mass, velocity = symmetric_set_up(rng, w, h)
    state = reference.State(np.zeros((h, w, 2)), velocity, mass, np.zeros((h, w, 3)), np.zeros((h, w), bool))
    params = reflow.Params()
    for _ in range(50):
        state = reference.step(state, params)
    assert np.abs(state.mass - state.mass[:, ::-1]).max() < 1e-9 * state.mass.max()
