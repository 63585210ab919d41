"""Mass conservation and the invariants that make it exact."""

import numpy as np
import pytest

import reflow
from tests.conftest import random_state, sim_centres

# Relative mass drift allowed over 2 000 steps of a closed box (float32 rounding).
DRIFT = 1e-5

VARIANTS = [
    {},
    {"stencil_radius": 2},
    {"density_estimator": "cell", "equation_of_state": "moroz"},
    {"diffusion_radius": 0.05},
    {"pipeline": "fused", "stencil_radius": 2},
    {"pipeline": "fused", "storage": "packed"},
    {"pipeline": "blocked"},
    {"pipeline": "streamed", "storage": "packed"},
    {"pipeline": "blocked", "storage": "packed", "density_estimator": "cell", "equation_of_state": "moroz"},
    {"stencil_radius": 2, "negative_pressure": "clip"},
]


@pytest.mark.parametrize("params", VARIANTS, ids=lambda p: ",".join(f"{k}={v}" for k, v in p.items()) or "defaults")
def test_closed_box_conserves_mass(rng, params):
    sim = reflow.Simulation(48, 40, gravity=(0.0, -0.01), **params)
    random_state(sim, rng, fill=0.5, solid_fraction=0.03)
    before = sim.total_mass()
    sim.step(2000)
    after = sim.total_mass()
    assert abs(after - before) / before < DRIFT


def test_sources_and_sinks_account_for_every_gram(rng):
    sim = reflow.Simulation(64, 48)
    random_state(sim, rng, fill=0.3, solid_fraction=0.0)
    mass0 = sim.total_mass()
    sim.add_source((12.0, 30.0), 3.0, velocity=(0.4, 0.0), colour=(0, 1, 0), density=1.0)
    sim.add_source((50.0, 30.0), size=(4.0, 6.0), velocity=(-0.3, 0.1), colour=(0, 0, 1), rate=2.5)
    sim.add_sink((32.0, 4.0), 4.0)
    sim.add_sink((60.0, 44.0), size=(6.0, 6.0), rate=0.5)
    for _ in range(10):
        sim.step(100)
        d = sim.diagnostics()
        expected = mass0 + d["injected"] - d["removed"]
        assert abs(d["mass"] - expected) / expected < DRIFT
    assert d["injected"] > 0 and d["removed"] > 0


def test_rate_source_injects_its_rate(rng):
    sim = reflow.Simulation(40, 40, gravity=(0.0, 0.0))
    sim.add_source((20.0, 20.0), 3.0, rate=1.5)
    sim.step(200)
    assert sim.injected_mass() == pytest.approx(300.0, rel=1e-6)
    assert sim.total_mass() == pytest.approx(300.0, rel=1e-6)


def test_drain_removes_what_it_covers():
    sim = reflow.Simulation(30, 30, gravity=(0.0, 0.0))
    sim.write(mass=np.full((30, 30), 1.0))
    sim.add_sink((15.0, 15.0), size=(10.0, 10.0))
    sim.step(1)
    assert sim.removed_mass() == pytest.approx(100.0, rel=1e-6)
    assert sim.total_mass() == pytest.approx(800.0, rel=1e-6)


def test_positions_stay_in_their_cells_and_obstacles_stay_dry(rng):
    sim = reflow.Simulation(40, 32, gravity=(0.0, -0.05), stencil_radius=2)
    state = random_state(sim, rng, fill=0.6, solid_fraction=0.15, speed=3.0)
    for _ in range(5):
        sim.step(100)
        s = sim.read()
        offset = s["position"] - sim_centres(sim)
        assert np.abs(offset).max() <= 0.5
        assert np.all(s["mass"][state.solid] == 0.0)
        # the clamp: no velocity component beyond the invariant's bound
        assert np.abs(s["velocity"]).max() <= sim.params.max_speed * (1 + 1e-6)


def test_obstacles_placed_over_fluid_count_as_removed(rng):
    sim = reflow.Simulation(20, 20)
    sim.write(mass=np.full((20, 20), 2.0))
    mask = np.zeros((20, 20), bool)
    mask[5:10, 5:10] = True
    sim.set_obstacles(mask)
    assert sim.removed_mass() == pytest.approx(50.0)
    assert sim.total_mass() == pytest.approx(750.0)


def test_momentum_is_conserved_without_external_forces(rng):
    """Pressure and viscosity act in equal and opposite pairs and the gather is mass-weighted,
    so momentum is exact while neither the speed clamp nor a wall acts."""
    n = 64
    sim = reflow.Simulation(n, n, gravity=(0.0, 0.0), stiffness=0.02, rest_density=1.2)
    yy, xx = np.mgrid[0:n, 0:n] + 0.5
    blob = (xx - n / 2) ** 2 + (yy - n / 2) ** 2 < 8**2
    sim.write(
        mass=np.where(blob, rng.uniform(0.8, 1.2, (n, n)), 0.0),
        velocity=np.where(blob[..., None], rng.uniform(-0.05, 0.05, (n, n, 2)), 0.0),
    )
    scale = sim.total_mass() * 0.05
    p0 = np.array(sim.momentum())
    sim.step(100)
    d = sim.diagnostics()
    assert d["max_speed"] < sim.params.max_speed  # a slow flow (the clamp acts before the gather, on each particle)
    assert np.abs(np.array(d["momentum"]) - p0).max() < 1e-5 * scale


EXTREMES = [
    {"stiffness": 1e6, "viscosity": 0.0, "gravity": (0.0, -1e3)},
    {"stiffness": 1e6, "exponent": 10.0, "stencil_radius": 2, "gravity": (5.0, -50.0)},
    {"diffusion_radius": 0.01, "viscosity": 0.0},
    {"diffusion_radius": 0.49, "gravity": (0.0, -100.0), "density_estimator": "cell", "equation_of_state": "moroz"},
    {"dt": 100.0, "viscosity": 0.0, "stiffness": 1e6},
    {"rest_density": 1e-3, "stiffness": 1e6, "equation_of_state": "moroz"},
]


@pytest.mark.filterwarnings("ignore:the speed of sound")
@pytest.mark.parametrize("params", EXTREMES, ids=lambda p: ",".join(f"{k}={v}" for k, v in p.items()))
def test_extreme_parameters_stay_finite(rng, params):
    sim = reflow.Simulation(32, 32, **params)
    random_state(sim, rng, fill=0.6, solid_fraction=0.05)
    mass0 = sim.total_mass()
    sim.step(1000)
    s = sim.read()
    for name, field in s.items():
        assert np.isfinite(field).all(), name
    assert abs(sim.total_mass() - mass0) / mass0 < DRIFT
    assert np.abs(s["position"] - sim_centres(sim)).max() <= 0.5


@pytest.mark.parametrize(
    "shape, params",
    [((32, 24), {}), ((32, 24), {"stencil_radius": 2}), ((16, 12, 10), {})],
    ids=("3x3", "5x5", "3x3x3"),
)
def test_a_full_box_at_rest_stays_at_rest(shape, params):
    """Every cell at the rest mass, no gravity: with negative pressure clipped (the default) the
    walls' density deficit pulls nothing, so nothing moves; with it kept, the fluid leaves the walls."""

    gravity = (0.0,) * len(shape)
    sim = reflow.Simulation(*shape, gravity=gravity, **params)
    rest = sim.params.rest_mass
    sim.write(mass=np.full(sim.shape, rest))
    sim.step(500)
    s = sim.read()
    assert np.abs(s["velocity"]).max() < 1e-6
    assert np.abs(s["mass"] - rest).max() < 1e-5 * rest
    kept = reflow.Simulation(*shape, gravity=gravity, negative_pressure="keep", **params)
    kept.write(mass=np.full(sim.shape, rest))
    kept.step(500)
    assert np.abs(kept.read()["velocity"]).max() > 1e-3
