"""Small scenes that run alike on a plain Simulation and a DistributedSimulation: obstacles,
sources and sinks straddling the rank borders of 2 and 3 ranks, fluid moving across them."""

from __future__ import annotations

import numpy as np

from reflow.sim.reference import cell_centres

#: name: (sides (x first), parameters, steps)
CASES = {
    "2d": ((20, 30), {"stiffness": 0.2, "viscosity": 0.05, "gravity": (0.003, -0.01)}, 40),
    "2d-radius-2-packed-fused": (
        (20, 36),
        {"stencil_radius": 2, "storage": "packed", "pipeline": "fused", "gravity": (0.0, -0.01)},
        30,
    ),
    "2d-cell-density": ((16, 24), {"density_estimator": "cell", "equation_of_state": "moroz"}, 30),
    "3d": ((8, 6, 18), {"stiffness": 0.2, "viscosity": 0.05, "gravity": (0.002, -0.004, -0.01)}, 20),
    "3d-packed": ((8, 6, 18), {"storage": "packed", "gravity": (0.0, 0.0, -0.01)}, 15),
}


def set_up(sim, *, emitters: bool = True) -> None:
    """Obstacles, fluid and (with ``emitters``) sources and sinks; the same calls for both kinds of
    simulation (a distributed one takes the arrays of its root rank)."""
    rng = np.random.default_rng(7)
    shape = sim.shape  # [y, x] or [z, y, x]; the slowest axis first
    rows, dims = shape[0], len(shape)
    solid = np.zeros(shape, bool)
    solid[rows // 3 - 2 : rows // 3 + 2, ..., 3:6] = True  # across the first border of 3 ranks
    solid[rows // 2 - 1 : rows // 2 + 1, ..., -4:-2] = True  # across the border of 2 ranks
    sim.set_obstacles(solid)
    mass = np.where(solid, 0.0, rng.uniform(0.2, 1.2, shape))
    mass[rng.random(shape) < 0.15] = 0.0
    position = cell_centres(shape) + rng.uniform(-0.5, 0.5, shape + (dims,))
    velocity = rng.uniform(-0.2, 0.2, shape + (dims,))
    sim.write(mass=mass, velocity=velocity, colour=rng.random(shape + (3,)), position=position)
    if not emitters:
        return
    centre = [side / 2 for side in sim.grid_size]
    across_third = (*centre[:-1], rows / 3)  # on the first border of 3 ranks
    across_half = (*centre[:-1], rows / 2)
    sim.add_source(across_third, 2.5, velocity=(0.1,) + (0.0,) * (dims - 1), colour=(1.0, 0.2, 0.1), rate=0.6)
    sim.add_source((2.0,) * (dims - 1) + (2 * rows / 3,), size=(3.0,) * dims, density=1.3)
    sim.add_sink(across_half, size=(4.0,) * (dims - 1) + (5.0,), rate=0.3)
    sim.add_sink((*centre[:-1], rows - 2.0), 2.0)


def make(kind, name: str, **options):
    """A simulation of case ``name``, set up: ``kind(*sides, **params, **options)``."""
    sides, params, _ = CASES[name]
    sim = kind(*sides, **params, **options)
    set_up(sim)
    return sim


def rewrite_mass(sim) -> None:
    """Step the "2d" case 5 steps, writing only its mass after the first: the other fields keep
    what the step made of them, halo rows included."""
    sim.step(1)
    rng = np.random.default_rng(11)
    solid = sim.obstacles
    mass = None if solid is None else np.where(solid, 0.0, rng.uniform(0.2, 1.2, sim.shape))
    sim.write(mass=mass)
    sim.step(4)
