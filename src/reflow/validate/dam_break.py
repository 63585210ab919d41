"""Dam break: the surge front of a collapsing square column against Martin & Moyce (1952).

A square column, ``a`` cells wide and high, stands in the corner of a tank ``5a`` long and
``1.25a`` high, at rest in hydrostatic equilibrium: each row holds the density that the
equation of state gives for ``p = ρ0 g (a - y)`` (:func:`hydrostatic_mass`). At ``t = 0`` it is
released. (With ``settle > 0`` it is instead held by a one-cell gate at ``x = a`` and left to
settle under gravity for that long, in units of ``sqrt(a / g)``, before the gate goes: the
column then starts from reflow's own rest state, which is not at rest, see the hydrostatic
case; docs/validation.md compares the two.) The front is the right edge of the last cell
column, counted from the end wall, that holds at least :data:`FRONT_DEPTH` cells of fluid
(``sum_y m / m_rest``); it is compared with :mod:`~reflow.validate.martin_moyce`'s Table 1 as
``Z = x / a`` against ``T = t sqrt(g / a)``.

Gravity is set by the Mach number (:mod:`~reflow.validate.setup`): Ritter's front speed
``2 sqrt(g a)`` is ``Ma = 0.1`` of the speed of sound. Measured:

- ``front error``: the largest ``|Z - Z_MM| / Z_MM`` over the table's rows (all of them lie
  before the front can reach the far wall); tolerance 10 % at full size (the task's target),
  15 % at the small size, whose column is 16 cells (a cell is 6 % of ``a``) and whose front
  is a cell or two thick;
- ``Mach``: the front's top speed (a least-squares slope over ``T`` windows of 0.2) over the
  speed of sound; tolerance 0.1, the weakly compressible limit;
- ``top-cell Mach``: the largest speed of any cell holding half the rest mass or more, over
  ``c``: the front and the lattice's noise (information);
- ``rms front error`` (information).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .common import Figure, Result, Timer, Units, check_size, device, flow_speed, params_text
from .martin_moyce import COLUMN_METRES, digitised, front
from .setup import COLLAPSE, Physics

NAME = "dam-break"
#: Fluid depth, in cells of fluid (``sum_y m / m_rest``), that makes a cell column part of the surge.
FRONT_DEPTH = 0.5
#: Tank length and height, in column widths.
TANK = (5.0, 1.25)
#: Dimensionless time the run covers (the table ends at T = 2.25).
T_END = 2.4
#: Width, in T, of the windows over which the front's speed is fitted.
SPEED_WINDOW = 0.2
#: Times (T) of the snapshots drawn in the plot.
SNAPSHOTS = (0.0, 0.8, 1.6, 2.4)
#: Kinematic viscosity of water, m²/s, for the Reynolds number of the experiment.
WATER_VISCOSITY = 1.0e-6


@dataclass(frozen=True)
class Size:
    column: int  # a, cells
    front_tolerance: float
    mach_tolerance: float = 0.1
    settle: float = 0.0  # in units of sqrt(a / g); 0: released from hydrostatic equilibrium
    samples: int = 96


SIZES = {
    "small": Size(column=16, front_tolerance=0.15),
    "full": Size(column=64, front_tolerance=0.10),
    "large": Size(column=256, front_tolerance=0.10),
}


@dataclass
class Collapse:
    """One run: the front ``Z`` at the times ``T``, the top cell speed at each sample, the
    parameters, the device and density snapshots."""

    column: int
    T: np.ndarray
    Z: np.ndarray
    top_speed: np.ndarray
    params: object
    device: str
    steps: int
    seconds: float
    snapshots: list = field(default_factory=list)
    depth: np.ndarray | None = None  # (samples, width): fluid depth of each cell column, in cells

    @property
    def c(self) -> float:
        return self.params.speed_of_sound

    def front_speed(self) -> tuple[np.ndarray, np.ndarray]:
        """The front's speed in cells per unit time, fitted over windows of :data:`SPEED_WINDOW` in T,
        at the windows' middles."""
        g = -self.params.gravity[1]
        scale = math.sqrt(self.column / g)  # time per unit of T
        x = self.Z * self.column
        t = self.T * scale
        half = SPEED_WINDOW / 2
        middles, speeds = [], []
        for centre in self.T:
            window = np.abs(self.T - centre) <= half + 1e-9
            if centre - half < self.T[0] - 1e-9 or centre + half > self.T[-1] + 1e-9 or window.sum() < 3:
                continue
            middles.append(centre)
            speeds.append(np.polyfit(t[window], x[window], 1)[0])
        return np.array(middles), np.array(speeds)

    def mach(self) -> float:
        _, speeds = self.front_speed()
        return float(speeds.max() / self.c) if speeds.size else 0.0


#: The runs made in this process, so that the resolution case reuses the dam break's (a run is
#: deterministic on a given device).
_RUNS: dict[tuple, Collapse] = {}


def collapse(column: int, physics: Physics = COLLAPSE, *, settle: float = 0.0, samples: int = 96) -> Collapse:
    """Run the dam break of a ``column``-cell square column and record its front (once a process
    for the same arguments)."""
    key = (column, physics, settle, samples)
    if key not in _RUNS:
        _RUNS[key] = _collapse(column, physics, settle, samples)
    return _RUNS[key]


def _collapse(column: int, physics: Physics, settle: float, samples: int) -> Collapse:
    from ..sim.simulation import Simulation

    timer = Timer()
    params = physics.params(column)
    g = -params.gravity[1]
    width, height = round(TANK[0] * column), round(TANK[1] * column)
    sim = Simulation(width, height, params)
    m_rest = params.rest_mass
    mass = np.zeros((height, width))
    mass[:column, :column] = hydrostatic_mass(params, column)[:, None]
    scale = math.sqrt(column / g)  # time per unit of T
    if settle > 0:
        gate = np.zeros((height, width), bool)
        gate[:, column] = True
        sim.set_obstacles(gate)
        sim.write(mass=mass)
        sim.step(round(settle * scale / params.dt))
        sim.set_obstacles(np.zeros((height, width), bool))
    else:
        sim.write(mass=mass)
    start = sim.step_count
    steps_total = round(T_END * scale / params.dt)
    T, Z, top, depths = [], [], [], []
    snapshots = []
    pending = list(SNAPSHOTS)
    for k in range(samples + 1):
        target = round(k * steps_total / samples)
        sim.step(target - (sim.step_count - start))
        state = sim.read()
        T.append((sim.step_count - start) * params.dt / scale)
        Z.append(front_position(state["mass"], m_rest) / column)
        top.append(flow_speed(state, params))
        depths.append(state["mass"].sum(axis=0) / m_rest)
        if pending and T[-1] >= pending[0] - 0.5 * T_END / samples:
            snapshots.append((T[-1], sim.render("density", origin="upper", scale=2.0 * m_rest)))
            pending.pop(0)
    result = Collapse(
        column, np.array(T), np.array(Z), np.array(top), params, device(sim), sim.step_count, 0.0, snapshots
    )
    result.depth = np.array(depths)
    sim.release()
    result.seconds = timer.seconds
    return result


def hydrostatic_mass(params, column: int) -> np.ndarray:
    """The mass of a cell in each of the ``column`` rows of a column at rest: the bulk rest mass
    times the density the equation of state gives for ``p = ρ0 g (a - y)`` at the row's centre."""
    g = -params.gravity[1]
    pressure = params.rest_density * g * (column - (np.arange(column) + 0.5))
    ratio = density_ratio(pressure, params)
    return params.rest_mass * ratio


def density_ratio(pressure, params) -> np.ndarray:
    """``ρ / ρ0`` at ``pressure``: the equation of state inverted."""
    pressure = np.asarray(pressure, float)
    if params.equation_of_state == "tait":
        return (1.0 + pressure / params.stiffness) ** (1.0 / params.exponent)
    # Moroz: p = k ρ (ρ/ρ0 - 1)
    return 0.5 * (1.0 + np.sqrt(1.0 + 4.0 * pressure / (params.stiffness * params.rest_density)))


def front_position(mass: np.ndarray, m_rest: float) -> float:
    """Distance from the end wall (``x = 0``) to the right edge of the last cell column holding at
    least :data:`FRONT_DEPTH` cells of fluid."""
    depth = mass.sum(axis=0) / m_rest
    wet = np.nonzero(depth >= FRONT_DEPTH)[0]
    return float(wet.max() + 1) if wet.size else 0.0


def errors(run: Collapse) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The table's times, its Z and the relative errors of the run's front there."""
    t_ref, z_ref = front()
    inside = t_ref <= run.T[-1]
    t_ref, z_ref = t_ref[inside], z_ref[inside]
    z = np.interp(t_ref, run.T, run.Z)
    return t_ref, z_ref, (z - z_ref) / z_ref


def reynolds(run: Collapse) -> float:
    """``sqrt(g a) a / nu`` of the run (0 viscosity: infinite)."""
    p = run.params
    g = -p.gravity[1]
    return math.sqrt(g * run.column) * run.column / p.viscosity if p.viscosity > 0 else math.inf


def describe(run: Collapse) -> dict:
    """Parameters and the unit mapping of a run, for the result's details."""
    p = run.params
    g = -p.gravity[1]
    units = Units.from_gravity(g, run.column, COLUMN_METRES)
    experiment_re = math.sqrt(9.81 * COLUMN_METRES) * COLUMN_METRES / WATER_VISCOSITY
    return {
        "params": params_text(p),
        "grid": f"{round(TANK[0] * run.column)}x{round(TANK[1] * run.column)}, column a = {run.column} cells",
        "steps": run.steps,
        "units": f"a = {COLUMN_METRES * 1e3:.2f} mm: " + units.describe(p.dt),
        "speed_of_sound": f"c = {run.c:.3g} cells/unit time = {units.speed(run.c):.3g} m/s",
        "reynolds": f"Re = sqrt(g a) a / ν = {reynolds(run):.3g} (the experiment: {experiment_re:.3g}); "
        f"ν = {p.viscosity:g} cells²/unit time = {units.viscosity(p.viscosity):.3g} m²/s",
    }


def run(size: str = "full", physics: Physics = COLLAPSE) -> Result:
    s = SIZES[check_size(size)]
    timer = Timer()
    collapse_run = collapse(s.column, physics, settle=s.settle, samples=s.samples)
    result = report(collapse_run, size, s)
    result.seconds = timer.seconds
    return result


def report(collapse_run: Collapse, size: str, s: Size) -> Result:
    """The Result of a run, measured against the tolerances of ``s``; ``size`` labels it."""
    t_ref, z_ref, rel = errors(collapse_run)
    figures = [
        Figure("front error", float(np.abs(rel).max()), s.front_tolerance, format=".1%"),
        Figure("rms front error", float(np.sqrt(np.mean(rel**2))), format=".1%"),
        Figure("Mach", collapse_run.mach(), s.mach_tolerance, format=".3f"),
        Figure("top-cell Mach", float(collapse_run.top_speed.max() / collapse_run.c), format=".3f"),
        Figure("a", collapse_run.column, format="d", unit="cells"),
    ]
    result = Result(
        NAME,
        size,
        figures,
        collapse_run.device,
        details=describe(collapse_run),
        series={"run": collapse_run, "t_ref": t_ref, "z_ref": z_ref, "rel": rel},
        plot=plot,
        inches=(11.0, 10.0),
        seconds=collapse_run.seconds,
    )
    result.footer = footer(result.details)
    return result


def footer(details: dict) -> str:
    return (
        f"{details['params']} | {details['grid']} | {details['units']}\n"
        f"{details['speed_of_sound']} | {details['reynolds']}"
    )


def draw_front(ax, runs, *, band: float | None = None) -> None:
    """Z(T) of ``runs`` against the table and the digitised points."""
    t_ref, z_ref = front()
    t_dig, z_dig = digitised()
    if band is not None:
        ax.fill_between(t_ref, z_ref * (1 - band), z_ref * (1 + band), color="0.88", label=f"table ± {band:.0%}")
    ax.plot(t_ref, z_ref, "ko", label="Martin & Moyce (1952), Table 1")
    ax.plot(t_dig, z_dig, "k^", mfc="none", label="digitised (TrixiParticles.jl)")
    for run in runs:
        ax.plot(run.T, run.Z, "-", label=f"reflow, a = {run.column} cells")
    ax.set_xlabel("T = t sqrt(g/a)")
    ax.set_ylabel("Z = x/a")
    ax.set_xlim(0, T_END)
    ax.set_ylim(0.9, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def plot(result: Result, figure) -> None:
    run_ = result.series["run"]
    grid = figure.add_gridspec(2, 2, height_ratios=(3, 2.4))
    front_ax = figure.add_subplot(grid[0, 0])
    draw_front(front_ax, [run_], band=result.figure("front error").limit)
    front_ax.set_title(f"surge front: worst error {result['front error']:.1%}")
    error_ax = figure.add_subplot(grid[0, 1])
    error_ax.axhline(0, color="0.6", linewidth=0.8)
    limit = result.figure("front error").limit
    error_ax.axhspan(-limit, limit, color="0.9")
    error_ax.plot(result.series["t_ref"], result.series["rel"], "o-")
    speed_ax = error_ax.twinx()
    middles, speeds = run_.front_speed()
    speed_ax.plot(middles, speeds / run_.c, color="tab:red", linewidth=1)
    speed_ax.set_ylabel("front speed / c (Mach)", color="tab:red")
    error_ax.set_xlabel("T")
    error_ax.set_ylabel("(Z − Z_MM) / Z_MM")
    error_ax.set_title(f"relative error; Mach {result['Mach']:.3f} (front), {result['top-cell Mach']:.2f} (top cell)")
    error_ax.grid(alpha=0.3)
    snapshots = grid[1, :].subgridspec(2, 2, hspace=0.0, wspace=0.02)
    for k, (t, image) in enumerate(run_.snapshots[:4]):
        ax = figure.add_subplot(snapshots[k // 2, k % 2])
        ax.imshow(image, interpolation="nearest", aspect="equal")
        ax.set_title(f"density at T = {t:.2f}", fontsize=8)
        ax.axis("off")
