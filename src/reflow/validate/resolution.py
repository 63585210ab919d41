"""Resolution: the dam break at three column sizes; the front curve must converge.

The dam break of :mod:`~reflow.validate.dam_break` runs with the column ``a`` cells wide for
each ``a`` of :attr:`Size.columns`, as the same flow: the same tank in column widths, gravity
from the same Mach number, and the same Reynolds number ``sqrt(g a) a / ν``. Since
``sqrt(g a)`` is the same number of cells a step at every size (a fixed fraction of the speed
of sound), that is a viscosity in cells² a step that grows with the column:
``ν = ν_finest · a / a_finest``, the finest column running with the physics' own viscosity
(so that it is the dam-break case's run at that size). With a fixed viscosity in cells the
Reynolds number would double with every doubling of the column, and the runs would be three
different flows. The fronts ``Z(T)`` are compared on a common
grid of ``T`` from :data:`T_FROM` to the end: ``d1`` is the mean ``|Z_2 - Z_1|`` of the
coarsest pair, ``d2`` that of the finest. Measured:

- ``d2/d1``: below 1 when the differences shrink (the tolerance);
- ``order``: ``log(d1/d2) / log(ratio)`` for a constant refinement ratio (information);
- ``Re``: the Reynolds number of all three runs (information);
- ``d1``, ``d2`` and each run's worst error against Martin & Moyce (information).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .common import Figure, Result, Timer, check_size
from .dam_break import T_END, collapse, describe, draw_front, errors, reynolds
from .setup import COLLAPSE, Physics

NAME = "resolution"
#: The curves are compared from this T on (before it the fronts have moved less than a cell at
#: the coarsest size).
T_FROM = 0.25


@dataclass(frozen=True)
class Size:
    columns: tuple[int, int, int]
    tolerance: float = 1.0  # d2/d1 must be below it: the differences shrink


SIZES = {
    "small": Size(columns=(8, 12, 16)),
    "full": Size(columns=(16, 32, 64)),
    "large": Size(columns=(64, 128, 256)),
}


def run(size: str = "full", physics: Physics = COLLAPSE) -> Result:
    s = SIZES[check_size(size)]
    timer = Timer()
    runs = [collapse(a, same_flow(physics, a, s.columns[-1])) for a in s.columns]
    grid = np.linspace(T_FROM, T_END, round((T_END - T_FROM) / 0.025) + 1)
    curves = [np.interp(grid, r.T, r.Z) for r in runs]
    d1 = float(np.abs(curves[1] - curves[0]).mean())
    d2 = float(np.abs(curves[2] - curves[1]).mean())
    ratio = d2 / d1 if d1 > 0 else math.inf
    r1, r2 = s.columns[1] / s.columns[0], s.columns[2] / s.columns[1]
    order = math.log(d1 / d2) / math.log(r1) if d2 > 0 and d1 > 0 and math.isclose(r1, r2) else math.nan
    figures = [
        Figure("d2/d1", ratio, s.tolerance, kind="below", format=".3f"),
        Figure("d1", d1, format=".3f"),
        Figure("d2", d2, format=".3f"),
        *([Figure("order", order, format=".2f")] if math.isfinite(order) else []),  # of a constant ratio only
        Figure("Re", reynolds(runs[-1]), format=".3g"),
    ]
    for r in runs:
        figures.append(Figure(f"front error a={r.column}", float(np.abs(errors(r)[2]).max()), format=".1%"))
    result = Result(
        NAME,
        size,
        figures,
        runs[-1].device,
        details=dict(
            describe(runs[-1]),
            columns=", ".join(f"{r.column} (ν {r.params.viscosity:g})" for r in runs),
        ),
        series={"runs": runs, "grid": grid, "curves": curves},
        plot=plot,
    )
    result.footer = f"{result.details['params']} (a = {runs[-1].column}); columns {result.details['columns']} cells"
    result.seconds = timer.seconds
    return result


def same_flow(physics: Physics, column: int, finest: int) -> Physics:
    """``physics`` for a ``column``-cell column with the Reynolds number it has at ``finest`` cells."""
    return dataclasses.replace(physics, viscosity=physics.viscosity * column / finest)


def plot(result: Result, figure) -> None:
    runs, grid, curves = result.series["runs"], result.series["grid"], result.series["curves"]
    front_ax, diff_ax = figure.subplots(1, 2)
    draw_front(front_ax, runs)
    front_ax.set_title("surge front at three resolutions")
    for (a, za), (b, zb) in zip(zip(runs, curves), zip(runs[1:], curves[1:])):
        diff_ax.plot(grid, zb - za, label=f"a = {b.column} − a = {a.column}: mean |ΔZ| {np.abs(zb - za).mean():.3f}")
    diff_ax.axhline(0, color="0.6", linewidth=0.8)
    diff_ax.set_xlabel("T = t sqrt(g/a)")
    diff_ax.set_ylabel("ΔZ between successive resolutions")
    diff_ax.set_title(
        f"d2/d1 = {result['d2/d1']:.3f}"
        + "".join(f", order {f.value:.2f}" for f in result.figures if f.name == "order")
    )
    diff_ax.legend(fontsize=8)
    diff_ax.grid(alpha=0.3)
