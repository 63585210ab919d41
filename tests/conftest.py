"""Shared helpers: random states that exercise every branch of the passes."""

import numpy as np
import pytest

from reflow.sim import reference


def random_state(sim, rng, fill=0.7, solid_fraction=0.08, speed=0.8):
    """Write a random state (fluid in ``fill`` of the cells, random obstacles) into ``sim``
    and return the same state, as the GPU holds it in float32, as a reference State."""
    shape, dims = sim.shape, sim.dimensions
    solid = rng.random(shape) < solid_fraction
    mass = np.where(rng.random(shape) < fill, rng.uniform(0.2, 2.0, shape), 0.0)
    mass[solid] = 0.0
    offset = rng.uniform(-0.5, 0.5, shape + (dims,))
    velocity = rng.uniform(-speed, speed, shape + (dims,))
    colour = rng.random(shape + (3,))
    sim.set_obstacles(solid)
    sim.write(mass=mass, velocity=velocity, colour=colour, position=sim_centres(sim) + offset)
    f32 = lambda a: a.astype(np.float32).astype(np.float64)
    return reference.State(f32(offset), f32(velocity), f32(mass), f32(colour), solid)


def sim_centres(sim):
    return reference.cell_centres(sim.shape)


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)
