"""The shared part of the validation cases: figures, results, units, the reference data."""

import math

import numpy as np
import pytest

from reflow.validate import martin_moyce
from reflow.validate.common import Figure, Result, Units
from reflow.validate.setup import COLLAPSE, gravity


@pytest.mark.parametrize(
    "figure,passed",
    [
        (Figure("x", 0.5, 1.0), True),
        (Figure("x", 1.5, 1.0), False),
        (Figure("x", 1.5, 1.0, kind="min"), True),
        (Figure("x", float("nan"), 1.0), False),
        (Figure("x", 3.0), None),
        (Figure("x", np.float64(1.5), 1.0), False),  # a numpy figure gives a Python bool, which `is False`
    ],
)
def test_a_figure_passes_its_tolerance(figure, passed):
    assert figure.passed is passed
    assert ("MISS" in figure.text()) is (passed is False)


def test_a_result_passes_when_every_tolerance_does(tmp_path):
    result = Result("case", "small", [Figure("a", 1.0, 2.0), Figure("b", 7.0)], "some renderer")
    assert result.passed and result["b"] == 7.0
    assert result.line().startswith("case [small,") and "pass" in result.line()
    result.figures.append(Figure("c", 3.0, 2.0))
    assert not result.passed and "MISS" in result.line()
    with pytest.raises(KeyError, match="has no figure 'd'"):
        result.figure("d")
    path = result.write_plot(tmp_path / "case.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["case.png"]  # written atomically, nothing left over


def test_units_map_gravity_to_standard_gravity():
    units = Units.from_gravity(g=1e-5, cells=64, metres=0.05715)
    assert units.cell_metres == pytest.approx(0.05715 / 64)
    # g cells per time² is 9.81 m/s²
    assert 1e-5 * units.cell_metres / units.time_seconds**2 == pytest.approx(9.81)
    assert units.speed(1.0) == pytest.approx(units.cell_metres / units.time_seconds)
    assert units.viscosity(1.0) == pytest.approx(units.cell_metres**2 / units.time_seconds)


def test_gravity_follows_the_mach_number():
    p = COLLAPSE.params(32)
    c = p.speed_of_sound
    g = -p.gravity[1]
    assert 2 * math.sqrt(g * 32) == pytest.approx(COLLAPSE.mach * c)  # Ritter's front speed is Ma c
    assert gravity(p, 0.2, 32) == pytest.approx(4 * g)
    assert c * p.dt <= p.stencil_radius - p.diffusion_radius  # sound crosses less than the stencil's reach


def test_martin_moyce_table():
    t, z = martin_moyce.front()
    assert np.all(np.diff(t) > 0) and np.all(np.diff(z) > 0)
    # the fronts are timed at half-inch stations: (2.75 in, 3.25 in, ...) / 2.25 in = 11/9, 13/9, ...
    assert np.allclose(z * 9, np.arange(11, 32, 2), atol=0.05)
    # the digitised points agree with the table to 0.05 in T
    t_dig, z_dig = martin_moyce.digitised()
    inside = z_dig >= z[0]
    assert np.abs(np.interp(z_dig[inside], z, t) - t_dig[inside]).max() < 0.06
    # below Ritter's frictionless front speed 2 sqrt(g a): dZ/dT < 2
    assert (np.diff(z) / np.diff(t)).max() < 2.0


@pytest.mark.parametrize("eos,exponent", [("tait", 1.0), ("tait", 7.0), ("moroz", 1.0)])
def test_the_dam_break_starts_in_hydrostatic_equilibrium(eos, exponent):
    from reflow.sim import reference
    from reflow.validate.dam_break import hydrostatic_mass

    p = COLLAPSE.params(16).replace(equation_of_state=eos, exponent=exponent)
    g = -p.gravity[1]
    mass = hydrostatic_mass(p, 16)
    density = mass / p.rest_mass * p.rest_density
    # each row's density gives, through the equation of state, the weight of the fluid above it
    depth = 16 - (np.arange(16) + 0.5)
    assert reference.equation_of_state(density, p) == pytest.approx(p.rest_density * g * depth, rel=1e-9)
    assert np.all(np.diff(mass) < 0)  # denser at the bottom


def test_every_case_has_every_size():
    from reflow.validate import CASES, SIZES, case

    for name in CASES:
        assert set(case(name).SIZES) == set(SIZES), name
