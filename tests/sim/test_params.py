"""Validation of parameters and sizes: every bad value gives a ValueError naming the field,
the value and what is allowed."""

import math
import warnings

import numpy as np
import pytest

import reflow
from reflow import Params
from reflow.sim.params import stability_warning, viscosity_limit

BAD_PARAMS = [
    ("dt", 0.0, "[1e-06, 100]"),
    ("dt", -1.0, "[1e-06, 100]"),
    ("dt", math.nan, "finite"),
    ("dt", "fast", "real number"),
    ("diffusion_radius", 0.0, "[0.01, 0.49]"),
    ("diffusion_radius", 0.5, "[0.01, 0.49]"),
    ("diffusion_radius", math.inf, "finite"),
    ("stencil_radius", 3, "1 (3x3 stencil) or 2"),
    ("stencil_radius", True, "1 (3x3 stencil) or 2"),
    ("stencil_radius", 2.0, "1 (3x3 stencil) or 2"),
    ("kernel_radius", 2.0, "[0.5, 1.5]"),
    ("rest_density", 0.0, "[1e-06, 1e+06]"),
    ("rest_density", 1e-160, "[1e-06, 1e+06]"),
    ("stiffness", -1.0, "[0, 1e+06]"),
    ("stiffness", 1e9, "[0, 1e+06]"),
    ("exponent", 0.5, "[1, 10]"),
    ("viscosity", -0.1, "[0,"),
    ("viscosity", 10.0, "[0,"),
    ("gravity", (0.0,), "2 numbers"),
    ("gravity", (0.0, math.nan), "finite"),
    ("gravity", 9.81, "2 numbers"),
    ("gravity", "ab", "2 numbers"),
    ("dt", 1e-39, "[1e-06, 100]"),
    ("density_estimator", "sph", "'kernel', 'cell'"),
    ("equation_of_state", "ideal", "'tait', 'moroz'"),
    ("negative_pressure", "drop", "'keep', 'clip'"),
    ("max_speed", -1.0, "> 0"),
    ("dt", np.bool_(True), "real number"),
    ("dt", np.complex128(0.5 + 3j), "real number"),
    ("gravity", {-0.004, 0.0}, "2 numbers"),  # a set's order is not the components'
    ("gravity", {"x": 0.0, "y": -0.004}, "2 numbers"),
]


def test_float32_values_at_the_edges_are_the_edges():
    p = Params(diffusion_radius=np.float32(0.49), dt=np.float32(1e-6), rest_density=np.float32(1e-6))
    assert (p.diffusion_radius, p.dt, p.rest_density) == (0.49, 1e-6, 1e-6)
    assert Params(diffusion_radius=np.float32(0.01)).diffusion_radius == 0.01
    with pytest.raises(ValueError, match="diffusion_radius = 0.4900001 is not allowed"):
        Params(diffusion_radius=0.4900001)


@pytest.mark.parametrize(
    "params,name,bound",
    [
        ({"kernel_radius": 0.5, "viscosity": 1.0}, "viscosity", r"\[0, ([0-9.e-]+)\]"),
        ({"dt": 40.5, "viscosity": 1.0}, "viscosity", r"\[0, ([0-9.e-]+)\]"),  # 0.00625 less a rounding
        ({"dt": 9, "viscosity": 0.0, "max_speed": 1.0}, "max_speed", r"<= ([0-9.e-]+) "),
    ],
)
def test_the_bound_an_error_names_is_allowed(params, name, bound):
    """Printed rounded down, so that a value copied from the message is taken."""
    import re

    with pytest.raises(ValueError) as error:
        Params(**params)
    (largest,) = re.search(bound, str(error.value)).groups()
    assert getattr(Params(**{**params, name: float(largest)}), name) == float(largest)


@pytest.mark.parametrize("name,value,allowed", BAD_PARAMS, ids=lambda x: repr(x))
def test_bad_parameter_is_named(name, value, allowed):
    with pytest.raises(ValueError) as error:
        Params(**{name: value})
    message = str(error.value)
    assert message.startswith(name.split("[")[0]) and allowed in message
    shown = [repr(v) for v in value] if isinstance(value, tuple) else [repr(value)]
    assert any(text in message for text in shown)


def test_max_speed_that_breaks_the_invariant():
    with pytest.raises(
        ValueError, match=r"diffusion_radius .*invariant dt\*max_speed \+ diffusion_radius <= stencil_radius"
    ):
        Params(dt=1.0, diffusion_radius=0.4, max_speed=0.7)
    assert Params(dt=1.0, diffusion_radius=0.4, max_speed=0.6).max_speed == 0.6
    assert Params(dt=0.5, diffusion_radius=0.25).max_speed == pytest.approx(1.5)


def test_defaults_satisfy_the_invariant():
    for radius in (1, 2):
        p = Params(stencil_radius=radius)
        assert p.dt * p.max_speed + p.diffusion_radius <= p.stencil_radius
        assert p.kernel_radius == radius + 0.5


def test_simulation_rejects_unknown_parameter():
    with pytest.raises(TypeError, match="unknown parameter.*viscosty"):
        reflow.Simulation(8, 8, viscosty=0.1)
    with pytest.raises(ValueError, match="viscosty: did you mean 'viscosity'\\?"):
        reflow.Simulation(8, 8, viscosty=0.1)
    with pytest.raises(ValueError, match="unknown parameter.*bogus"):
        reflow.Simulation(8, 8, params={"bogus": 1})


@pytest.mark.parametrize(
    "width,height,field",
    [
        (0, 8, "width"),
        (8, -3, "height"),
        (8.5, 8, "width"),
        ("8", 8, "width"),
        (10**7, 10**7, "width"),
        (True, 8, "width"),
    ],
)
def test_bad_sizes(width, height, field):
    with pytest.raises(ValueError, match=field):
        reflow.Simulation(width, height)


def test_grid_too_large_for_the_device():
    with pytest.raises(ValueError, match="cells is not allowed"):
        reflow.Simulation(60000, 60000)


def test_params_object_and_keywords():
    base = Params(stiffness=0.2)
    sim = reflow.Simulation(8, 8, base, viscosity=0.05)
    assert sim.params.stiffness == 0.2 and sim.params.viscosity == 0.05
    sim.set_params(stencil_radius=2)
    assert sim.params.stencil_radius == 2 and sim.params.max_speed == pytest.approx(2 - sim.params.diffusion_radius)
    with pytest.raises(ValueError, match="dt"):
        sim.set_params(dt=-1)
    assert sim.params.stencil_radius == 2  # a rejected change keeps the old parameters


def test_gravity_follows_the_grid_s_dimensions():
    assert reflow.Simulation(4, 4, 4, gravity=np.array([0.0, -0.004])).params.gravity == (0.0, -0.004, 0.0)
    assert reflow.Simulation(4, 4, Params(dim=3)).params.gravity == (0.0, -0.004)  # the 3D default, in the plane
    with pytest.raises(ValueError, match=r"gravity = \(0.0, 0.0, 1.0\) is not allowed: expected 2 numbers"):
        reflow.Simulation(4, 4, Params(dim=3, gravity=(0.0, 0.0, 1.0)))
    three = Params(gravity=(0.0, 0.0, -0.01))  # three components make parameters of a 3D grid
    assert three.dim == 3 and reflow.Simulation(4, 4, 4, three).params.gravity == (0.0, 0.0, -0.01)
    with pytest.raises(ValueError, match=r"gravity = \(0.0, -0.01, 0.0\) is not allowed: expected 2 numbers"):
        reflow.Simulation(4, 4, Params(gravity=(0.0, -0.01, 0.0)))  # as Simulation(4, 4, gravity=...) is


def test_viscosity_is_bounded_by_the_lattice_on_the_5x5_stencil():
    """Morris's explicit viscosity is stable on the lattice at rest up to nu dt = 0.540 on the 5x5
    stencil (a column at rest blows up between 0.54 and 0.56), below h^2/8 = 0.78 there."""
    assert viscosity_limit(Params(stencil_radius=2)) == pytest.approx(0.9 * 0.5402, abs=1e-4)
    assert viscosity_limit(Params(stencil_radius=1)) == pytest.approx(0.9 * 1.5**2 / 8)
    assert viscosity_limit(Params(stencil_radius=2, dt=0.5)) == pytest.approx(2 * 0.9 * 0.5402, abs=2e-4)
    with pytest.raises(ValueError, match=r"^viscosity = 0\.6 is not allowed: must lie in \[0, 0\.4861\] at dt = 1"):
        Params(stencil_radius=2, viscosity=0.6)
    assert Params(stencil_radius=2, viscosity=0.48).viscosity == 0.48


def test_a_kernel_without_neighbours_bounds_the_viscosity_by_its_width():
    """With h <= 1 no neighbour lies within the kernel: the lattice's limit has no pair to
    count, and the bound is 0.9 h^2 / 8."""
    p = Params(kernel_radius=0.7, viscosity=0.05)
    assert p.kernel_radius == 0.7
    with pytest.raises(ValueError, match=r"viscosity = 0.1 is not allowed: must lie in \[0, 0.05512\]"):
        Params(kernel_radius=0.7)


def test_rest_mass_is_the_rest_density_over_the_lattice_density():
    p = Params()
    # a unit-mass lattice: W(0) + 4 W(1) + 4 W(sqrt 2) with h = 1.5
    assert p.lattice_density == pytest.approx(1.16981, abs=1e-5)
    assert p.replace(rest_density=2.0).rest_mass == pytest.approx(2.0 / 1.16981, rel=1e-5)
    assert p.replace(density_estimator="cell").rest_mass == p.rest_density
    assert p.replace(stencil_radius=2).lattice_density == pytest.approx(1.0138, abs=1e-4)
    assert p.replace(dim=3).lattice_density > p.lattice_density  # 27 neighbours, the 3D kernel


def test_dimensions_are_whole():
    assert type(Params(dim=3.0).dim) is int
    with pytest.raises(ValueError, match=r"dim = 2.5 is not allowed: the grid has 2 or 3 dimensions"):
        Params(dim=2.5)


def test_an_integer_beyond_any_float_is_named_by_its_size():
    with pytest.raises(ValueError, match=r"^viscosity = an integer of 1329 bits is not allowed: expected a finite"):
        Params(viscosity=10**400)


def test_speed_of_sound():
    assert Params(stiffness=0.5, exponent=7.0, rest_density=2.0).speed_of_sound == pytest.approx(math.sqrt(0.5 * 7 / 2))
    assert Params(stiffness=0.5, exponent=7.0, equation_of_state="moroz").speed_of_sound == pytest.approx(
        math.sqrt(0.5)
    )


def test_sound_beyond_the_step_s_reach_is_warned_of():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sim = reflow.Simulation(16, 12)  # the defaults keep sound within reach: c dt = 0.5 <= R - r = 0.51
        sim.set_params(stiffness=0.2601)  # the largest stiffness the warning below names
        sim.set_params(stiffness=0.25, dt=1.02)  # the largest dt it names at the default stiffness
    with pytest.warns(
        UserWarning, match=r"c = 1 cells per unit time \(stiffness = 1\) gives c \* dt = 1, beyond the 0\.51 "
    ):
        reflow.Simulation(16, 12, stiffness=1.0)
    with pytest.warns(UserWarning, match=r"stiffness <= 0\.2601 or dt <= 0\.9311"):
        sim.set_params(stiffness=0.3, dt=1.0)
    with pytest.warns(UserWarning, match=r"c \* dt = 1\.02, beyond .* dt <= 1\.02 "):
        sim.set_params(stiffness=0.25, dt=2.04)
    with pytest.warns(UserWarning, match=r"clumps, 1\.5 times .* stiffness <= 0\.245 "):  # Moroz: c^2 = k (2 1.5 - 1)
        reflow.Simulation(16, 12, equation_of_state="moroz", stiffness=1.0, diffusion_radius=0.3)


@pytest.mark.parametrize("stiffness, settles", [(0.2601, True), (1.0, False)])
def test_sound_beyond_the_step_s_reach_keeps_fluid_from_settling(stiffness, settles):
    """The measurement behind the warning: a block of fluid settling in a box under gravity."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = reflow.Simulation(64, 48, stiffness=stiffness)
    mass = np.zeros(sim.shape, np.float32)
    mass[:30, :20] = sim.params.rest_mass
    sim.write(mass=mass)
    sim.step(3000)
    fastest = np.abs(sim.read()["velocity"]).max()
    assert (fastest < 0.7 * sim.params.max_speed) == settles, fastest


def test_a_narrow_box_bounds_the_speed_of_sound_and_the_exponent():
    said = stability_warning(Params(stencil_radius=2, diffusion_radius=0.01, stiffness=1.9**2))
    assert "beyond the 1.6 cells a step carries mass (0.8 stencil_radius, the most that boxes narrower" in said
    assert stability_warning(Params(stencil_radius=2, diffusion_radius=0.01, stiffness=1.6**2)) is None
    assert stability_warning(Params(diffusion_radius=0.49, exponent=4.0, stiffness=0.01)) is None
    for params, settled in (
        ({"diffusion_radius": 0.01, "exponent": 2.0, "stiffness": 0.02}, "exponent <= 1 settled"),
        ({"diffusion_radius": 0.49, "exponent": 7.0, "stiffness": 0.005}, "exponent <= 4 settled"),
        ({"stencil_radius": 2, "diffusion_radius": 0.05, "exponent": 10.0, "stiffness": 0.004}, "exponent <= 7"),
        ({"equation_of_state": "moroz", "diffusion_radius": 0.1, "stiffness": 0.04}, "grows as rho^2"),
        # sound within reach at rest, beyond it in a clump: 1.25 rho0 gives 10 ^ 4.5 = 2.7 times c
        ({"stencil_radius": 2, "diffusion_radius": 0.1, "exponent": 10.0, "stiffness": 0.064}, "1.25 times as dense"),
        ({"density_estimator": "cell", "negative_pressure": "keep", "stencil_radius": 2}, "clip the negative"),
        ({"density_estimator": "cell", "stencil_radius": 2, "exponent": 7.0, "stiffness": 0.05}, "exponent <= 4"),
        (
            {"density_estimator": "cell", "stencil_radius": 2, "dt": 0.25, "viscosity": 1.0},
            "viscosity <= 0.383674 settled",
        ),
    ):
        assert settled in stability_warning(Params(**params)), params


@pytest.mark.parametrize("exponent, settles", [(1.0, True), (4.0, False)])
def test_a_stiff_exponent_with_a_narrow_box_keeps_fluid_from_settling(exponent, settles):
    """The measurement behind the exponent's warning: a block settling in a box under gravity, c dt = 0.2."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = reflow.Simulation(32, 32, diffusion_radius=0.01, exponent=exponent, stiffness=0.04 / exponent)
    mass = np.zeros(sim.shape)
    mass[:16] = sim.params.rest_mass
    sim.write(mass=mass)
    fall = mass.sum() * 0.004 * 8  # the potential energy a fall of a quarter of the box frees
    energy = []
    for _ in range(10):
        sim.step(100)
        energy.append(sim.kinetic_energy() / fall)
    assert (max(energy) < 0.1) == settles, energy


@pytest.mark.parametrize("stiffness, settles", [(0.064, False), (0.048, True)])
def test_sound_within_reach_in_the_clumps_keeps_fluid_settling(stiffness, settles):
    """The measurement behind :data:`CLUMPING`: on 5x5 with r = 0.1 and Tait's exponent 10, c dt = 0.8
    at rest but 2.18 in a clump 1.25 times as dense ran away; the stiffness the warning names, 0.048, settles."""
    params = Params(stencil_radius=2, diffusion_radius=0.1, exponent=10.0, stiffness=stiffness)
    assert (stability_warning(params) is None) == settles
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = reflow.Simulation(32, 32, params)
    mass = np.zeros(sim.shape)
    mass[:16] = sim.params.rest_mass
    sim.write(mass=mass)
    fall = mass.sum() * 0.004 * 8
    energy = []
    for _ in range(10):
        sim.step(100)
        energy.append(sim.kinetic_energy() / fall)
    assert (max(energy) < 0.1) == settles, energy


@pytest.mark.parametrize(
    "changes, settles",
    [
        ({"exponent": 3.0}, True),
        ({"exponent": 7.0}, False),
        ({"dt": 0.25, "viscosity": 0.38}, True),
        ({"dt": 0.25, "viscosity": 1.7}, False),
        ({"viscosity": 0.15}, True),
        ({"viscosity": 0.34}, False),
    ],
)
def test_the_cell_estimator_settles_within_the_warnings(changes, settles):
    """The measurements behind :data:`CELL_SETTLED_EXPONENT` and :data:`CELL_VISCOSITY_SHARE`: a block
    settling under gravity on 5x5 (k = 0.05), for the same time of 1 500 units."""
    params = Params(density_estimator="cell", stencil_radius=2, stiffness=0.05, **changes)
    assert (stability_warning(params) is None) == settles
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = reflow.Simulation(20, 20, params)
    mass = np.zeros(sim.shape)
    mass[:10, :10] = sim.params.rest_mass
    sim.write(mass=mass)
    fall = mass.sum() * 0.004 * 5
    energy = []
    for _ in range(6):
        sim.step(round(250 / params.dt))
        energy.append(sim.kinetic_energy() / fall)
    assert (max(energy[1:]) < 0.1) == settles, energy


def test_at_the_largest_viscosity_allowed_a_free_blob_only_loses_kinetic_energy():
    """On the 3x3 stencil h^2/8 bounds the viscosity; at 0.999 of it a free blob's kinetic energy rose in
    100 of 600 steps (light edge cells at the speed clamp), at 0.9 of it, the bound allowed, in none."""
    rng = np.random.default_rng(11)
    params = {"gravity": (0.0, 0.0), "stiffness": 0.0}
    sim = reflow.Simulation(48, 48, **params, viscosity=viscosity_limit(Params(**params)))
    y, x = np.mgrid[0:48, 0:48] + 0.5
    blob = (x - 24) ** 2 + (y - 24) ** 2 < 10**2
    sim.write(
        mass=np.where(blob, sim.params.rest_mass * rng.uniform(0.5, 1.0, blob.shape), 0.0),
        velocity=np.where(blob[..., None], rng.uniform(-0.05, 0.05, blob.shape + (2,)), 0.0),
    )
    energy = [sim.kinetic_energy()]
    for _ in range(300):
        sim.step()
        energy.append(sim.kinetic_energy())
    assert (np.diff(energy) <= 0).all()


def test_a_dimension_or_speed_that_float32_cannot_hold_is_refused():
    with pytest.raises(ValueError, match=r"dim = \(2\+0j\) is not allowed"):
        Params(dim=2 + 0j)
    with pytest.raises(ValueError, match=r"max_speed = 1e-300 is not allowed: must be > 0 \(at least 1.17549e-38"):
        Params(max_speed=1e-300)  # 0 in float32: the fluid would never move
