"""What every validation case shares: sizes, figures with their tolerances, the result, units, plots.

A case is a module with a ``run(size) -> Result`` function. A :class:`Result` holds the case's
:class:`Figure`\\ s (a measured number, optionally with a tolerance it must meet), the arrays its
plot draws, the parameters it ran with and the device that ran it; it passes when every figure
with a tolerance meets it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..sim.params import Params

SIZES = ("small", "full", "large")  # large: for a GPU (hours on llvmpipe)
#: Standard gravity, m/s², that a case's gravity in cells per unit time squared stands for.
STANDARD_GRAVITY = 9.81
#: A cell holding less than this share of the rest mass a cell is spray, not fluid: it is left
#: out of the flow's speed (the density floor flings such slivers at the speed limit).
FLUID_SHARE = 0.5

FIGURE_INCHES = (11.0, 7.5)
DPI = 100


def check_size(size: str) -> str:
    if size not in SIZES:
        raise ValueError(f"size = {size!r} is not allowed: choose {' or '.join(SIZES)}")
    return size


@dataclass(frozen=True)
class Figure:
    """A measured number. With a ``limit`` it is a tolerance: ``value <= limit`` (``kind="max"``),
    ``value < limit`` (``"below"``) or ``value >= limit`` (``"min"``); without one it is reported only."""

    name: str
    value: float
    limit: float | None = None
    kind: str = "max"
    format: str = ".3g"
    unit: str = ""

    @property
    def passed(self) -> bool | None:
        if self.limit is None:
            return None
        if not math.isfinite(self.value):
            return False
        passes = {"max": self.value <= self.limit, "below": self.value < self.limit, "min": self.value >= self.limit}
        return bool(passes[self.kind])  # not numpy's bool

    def text(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        value = f"{self.value:{self.format}}{unit}"
        if self.limit is None:
            return f"{self.name} {value}"
        sign = {"max": "≤", "below": "<", "min": "≥"}[self.kind]
        mark = "" if self.passed else " MISS"
        return f"{self.name} {value} ({sign} {self.limit:{self.format}}{unit}{mark})"


@dataclass
class Result:
    """What a case measured. ``series`` holds the arrays the plot draws, ``details`` the parameters
    and the unit mapping, ``plot`` draws the result onto a matplotlib Figure."""

    case: str
    size: str
    figures: list[Figure]
    device: str
    details: dict = field(default_factory=dict)
    series: dict = field(default_factory=dict)
    plot: Callable | None = None
    seconds: float = 0.0
    inches: tuple[float, float] = FIGURE_INCHES
    footer: str = ""

    @property
    def passed(self) -> bool:
        return all(f.passed is not False for f in self.figures)

    def figure(self, name: str) -> Figure:
        for f in self.figures:
            if f.name == name:
                return f
        raise KeyError(f"{self.case} has no figure {name!r}; it has {', '.join(f.name for f in self.figures)}")

    def __getitem__(self, name: str) -> float:
        return self.figure(name).value

    def line(self) -> str:
        """One line of figures: the case, its verdict and each figure."""
        verdict = "pass" if self.passed else "MISS"
        figures = ", ".join(f.text() for f in self.figures)
        return f"{self.case} [{self.size}, {self.seconds:.0f} s]: {verdict}: {figures}"

    def draw(self):
        """The plot as a matplotlib Figure on the Agg canvas (pyplot untouched)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure as MplFigure

        figure = MplFigure(figsize=self.inches, dpi=DPI, layout="constrained")
        FigureCanvasAgg(figure)
        if self.plot is not None:
            self.plot(self, figure)
        verdict = "pass" if self.passed else "misses its tolerance"
        command = f"reflow validate {self.case} --size {self.size}" if self.size in SIZES else self.size
        figure.suptitle(f"{command}: {verdict}\n{self.device}", fontsize=10)
        if self.footer:
            lines = self.footer.count("\n") + 1
            margin = (0.1 + 0.13 * lines) / self.inches[1]  # inches of 7-point text, as a fraction
            figure.get_layout_engine().set(rect=(0, margin, 1, 1 - margin))
            figure.text(0.01, 0.01, self.footer, fontsize=7, va="bottom")
        return figure

    def write_plot(self, path: str | Path) -> Path:
        """Write the plot to a PNG, atomically."""
        from ..io.atomic import atomic_write

        path = Path(path)
        with atomic_write(path) as file:
            self.draw().savefig(file, format="png")
        return path


class Timer:
    def __init__(self):
        self.start = time.perf_counter()

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self.start


def device(sim) -> str:
    """The renderer that ran a simulation, as ``reflow info`` names it."""
    info = sim.ctx.info
    return f"{info['GL_RENDERER']} ({info['GL_VENDOR']}, OpenGL {info['GL_VERSION']})"


def flow_speed(state: dict, params: Params) -> float:
    """The fluid's top speed: the largest speed of a cell holding at least :data:`FLUID_SHARE` of
    the rest mass (near-empty cells, spray, are left out)."""
    fluid = state["mass"] >= FLUID_SHARE * params.rest_mass
    if not fluid.any():
        return 0.0
    return float(np.linalg.norm(state["velocity"][fluid].astype(np.float64), axis=-1).max())


def mean_speed(state: dict) -> float:
    """The mass-weighted mean speed ``sum m |v| / sum m``."""
    mass = state["mass"].astype(np.float64)
    total = mass.sum()
    if total <= 0:
        return 0.0
    return float((mass * np.linalg.norm(state["velocity"].astype(np.float64), axis=-1)).sum() / total)


@dataclass(frozen=True)
class Units:
    """A cell is ``cell_metres`` metres and a unit of simulation time is ``time_seconds`` seconds
    (one step is ``dt`` units), fixed by saying that gravity ``g`` (cells per unit time squared)
    is :data:`STANDARD_GRAVITY` and that ``cells`` cells are ``metres`` metres."""

    cell_metres: float
    time_seconds: float

    @classmethod
    def from_gravity(cls, g: float, cells: float, metres: float) -> Units:
        dx = metres / cells
        return cls(dx, math.sqrt(g * dx / STANDARD_GRAVITY))

    def metres(self, cells: float) -> float:
        return cells * self.cell_metres

    def seconds(self, time: float) -> float:
        return time * self.time_seconds

    def speed(self, cells_per_time: float) -> float:
        return cells_per_time * self.cell_metres / self.time_seconds

    def viscosity(self, cells2_per_time: float) -> float:
        return cells2_per_time * self.cell_metres**2 / self.time_seconds

    def describe(self, dt: float) -> str:
        return (
            f"a cell = {self.cell_metres * 1e3:.4g} mm, a step (dt = {dt:g}) = {self.seconds(dt) * 1e3:.4g} ms, "
            f"1 cell/step = {self.speed(1.0 / dt):.4g} m/s"
        )


def params_text(params: Params) -> str:
    """The parameters that matter for the physics, on one line."""
    return (
        f"dt={params.dt:g} R={params.stencil_radius} r={params.diffusion_radius:g} h={params.kernel_radius:g} "
        f"k={params.stiffness:g} λ={params.exponent:g} ρ0={params.rest_density:g} ν={params.viscosity:g} "
        f"g={-params.gravity[1]:.4g} {params.density_estimator}/{params.equation_of_state}"
        + (" p≥0" if params.negative_pressure == "clip" else "")
    )
