"""The validation cases at their small sizes: the figures, against the tolerances each case states.

Where a case misses its tolerance, that is a measured property of the method, described in
docs/validation.md: the test says so with a strict xfail (it turns red if the miss goes away, so
that the documentation is updated), and asserts what does hold.
"""

import math

import numpy as np
import pytest

KNOWN = "a known miss of the method, see docs/validation.md"


def test_budget_closes_the_mass_ledger(small):
    result = small("budget")
    assert result.passed
    assert result["ledger error"] <= 1e-5
    assert result["injected"] > 100.0  # the sources did fill the box
    energy = result.series["energy"]
    assert np.all(np.isfinite(energy)) and energy[-1] > 0
    assert result.series["step"][-1] == 2000


def test_hydrostatic_column_stays_a_column(small):
    result = small("hydrostatic")
    assert abs(result["surface"] - 20) <= 3  # the 20 rows neither drain nor boil away
    assert result["residual speed/sqrt(gD)"] < 0.05
    assert math.isfinite(result["slope error"])


def test_hydrostatic_column_comes_to_rest(small):
    result = small("hydrostatic")
    assert result.figure("residual speed/sqrt(gD)").passed


@pytest.mark.xfail(
    strict=True, reason=KNOWN + ": rows alternate in mass, which a 12-row fit of the slope does not average"
)
def test_hydrostatic_tolerances(small):
    assert small("hydrostatic").passed


def test_dam_break_stays_weakly_compressible_and_advances(small):
    result = small("dam-break")
    assert result["Mach"] <= 0.1
    run = result.series["run"]
    assert run.T[0] == 0 and run.T[-1] == pytest.approx(2.4, abs=0.05)
    assert run.Z[0] == pytest.approx(1.0, abs=1 / 16)  # the column starts behind the gate
    assert 1.5 < run.Z[-1] < 5.0  # it collapsed, and the front is inside the tank
    assert result["rms front error"] <= result["front error"]


@pytest.mark.xfail(
    strict=True,
    reason=KNOWN + ": at a 16-cell column (Reynolds number 1.3) the front lags Martin & Moyce's by up to 49 %",
)
def test_dam_break_front_within_tolerance(small):
    assert small("dam-break")["front error"] <= small("dam-break").figure("front error").limit


def test_resolution_brings_the_front_closer_to_the_data(small):
    result = small("resolution")
    errors = [result[f"front error a={a}"] for a in (8, 12, 16)]
    assert errors[2] < errors[0]
    assert result["d1"] > 0 and result["d2"] > 0


def test_resolution_differences_shrink(small):
    assert small("resolution")["d2/d1"] < 1.0


def test_plots_are_written(small, tmp_path):
    for name in ("hydrostatic", "dam-break", "budget", "resolution"):
        path = small(name).write_plot(tmp_path / f"{name}.png")
        assert path.stat().st_size > 10_000
