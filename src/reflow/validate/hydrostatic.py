"""Hydrostatic: a column of fluid at rest in a closed tank under gravity.

The tank is the whole grid (its border is solid); fluid fills its lower ``depth`` rows at the
bulk rest mass (:attr:`reflow.Params.rest_mass`), at rest, and settles under gravity.
At rest the pressure (the equation of state of the density the forces see,
:func:`reflow.render.fields.pressure`) must grow linearly with depth, ``dp/dy = -ρ0 g``, and
the fluid must stop moving. Measured:

- ``slope error``: ``|G - ρ0 g| / (ρ0 g)`` where ``G`` is the least-squares slope of the
  pressure, averaged over the tank's width (without ``2R`` cells at each side wall) and over
  the last :attr:`Size.samples` samples, against height in the bulk: from ``2R`` rows above
  the floor to ``2R`` rows below the settled surface (where the density has fallen to half);
- ``residual speed``: the mass-weighted mean speed at the end, as a fraction of the speed
  ``sqrt(g D)`` the column would reach by falling its depth;
- ``top-cell Mach``: the largest speed of a cell holding fluid at the end over ``c``
  (information: the lattice's noise).

Gravity is not the dam break's: there it is set so that the collapse stays below Mach 0.1,
which compresses a column at rest by 0.25 %, less than the lattice's density noise; here the
column is compressed by :data:`COMPRESSION`.

Tolerances: the slope within 5 % at full size and 10 % at the small size (whose bulk is a few
kernel widths deep); the residual speed below 1 % of ``sqrt(g D)`` at either size: a fluid at
rest must be quieter than the slowest flow the dam break measures by two orders of magnitude.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..render import fields
from ..sim.params import Params
from .common import Figure, Result, Timer, Units, check_size, device, mean_speed, params_text
from .setup import AT_REST, Physics

NAME = "hydrostatic"
#: ``g D / c²``: the column's bottom is this much denser than its top (1 %: ``c = 10 sqrt(g D)``,
#: the usual weakly compressible choice; the dam break's Mach rule would give 0.25 %, which the
#: lattice's density noise hides).
COMPRESSION = 0.01
#: The column stands for the 2¼ in column of Martin & Moyce's experiment, for the unit mapping.
DEPTH_METRES = 0.05715


@dataclass(frozen=True)
class Size:
    width: int  # cells
    depth: int  # rows of fluid
    headroom: int  # empty rows above it
    settle: float  # settling time, in units of sqrt(depth / g)
    samples: int  # pressure samples averaged at the end
    spacing: int  # steps between samples
    slope_tolerance: float
    speed_tolerance: float


SIZES = {
    "small": Size(
        width=32, depth=20, headroom=6, settle=3.0, samples=10, spacing=25, slope_tolerance=0.10, speed_tolerance=0.01
    ),
    "full": Size(
        width=96, depth=64, headroom=12, settle=3.0, samples=20, spacing=50, slope_tolerance=0.05, speed_tolerance=0.01
    ),
    "large": Size(
        width=384,
        depth=256,
        headroom=48,
        settle=3.0,
        samples=20,
        spacing=100,
        slope_tolerance=0.05,
        speed_tolerance=0.01,
    ),
}


def run(size: str = "full", physics: Physics = AT_REST) -> Result:
    from ..sim.simulation import Simulation

    s = SIZES[check_size(size)]
    timer = Timer()
    params = dataclasses.replace(physics, mach=2.0 * math.sqrt(COMPRESSION)).params(s.depth)
    g = -params.gravity[1]
    height = s.depth + s.headroom
    sim = Simulation(s.width, height, params)
    mass = np.zeros((height, s.width))
    mass[: s.depth] = params.rest_mass
    sim.write(mass=mass)
    time_scale = math.sqrt(s.depth / g)
    sim.step(round(s.settle * time_scale / params.dt))
    pressure = np.zeros(height)
    density = np.zeros(height)
    margin = 2 * params.stencil_radius
    for _ in range(s.samples):
        sim.step(s.spacing)
        state = sim.read()
        pressure += fields.pressure(state, params)[:, margin:-margin].mean(axis=1) / s.samples
        density += fields.density(state, params)[:, margin:-margin].mean(axis=1) / s.samples
    result = measure(state, pressure, density, params, s, margin)
    result.size = size
    result.device = device(sim)
    result.details.update(
        params=params_text(params),
        grid=f"{s.width}x{height}",
        steps=sim.step_count,
        units=Units.from_gravity(g, s.depth, DEPTH_METRES).describe(params.dt),
        compression=f"g D / c² = {g * s.depth / params.speed_of_sound**2:.3g}",
    )
    d = result.details
    result.footer = f"{d['params']} | {d['grid']} | {d['compression']} | depth = 2¼ in: {d['units']}"
    sim.release()
    result.seconds = timer.seconds
    return result


def settled_surface(density: np.ndarray, params: Params) -> float:
    """The height (rows from the floor) where the mean density first falls below half the rest density."""
    below = np.nonzero(density < 0.5 * params.rest_density)[0]
    return float(below[0]) if below.size else float(density.size)


def measure(state: dict, pressure: np.ndarray, density: np.ndarray, params: Params, s: Size, margin: int) -> Result:
    g = -params.gravity[1]
    surface = settled_surface(density, params)
    heights = np.arange(pressure.size) + 0.5
    bulk = (heights >= margin) & (heights <= surface - margin)
    slope, offset = np.polyfit(heights[bulk], pressure[bulk], 1)
    expected = params.rest_density * g
    slope_error = abs(-slope - expected) / expected
    residual = mean_speed(state) / math.sqrt(g * s.depth)
    fluid = state["mass"] > 0
    top = float(np.linalg.norm(state["velocity"][fluid], axis=-1).max()) if fluid.any() else 0.0
    figures = [
        Figure("slope error", slope_error, s.slope_tolerance, format=".2%"),
        Figure("G/(ρ0 g)", -slope / expected, format=".3f"),
        Figure("residual speed/sqrt(gD)", residual, s.speed_tolerance, format=".2%"),
        Figure("top-cell Mach", top / params.speed_of_sound, format=".3f"),
        Figure("surface", surface, format=".1f", unit="rows"),
    ]
    series = {
        "heights": heights,
        "pressure": pressure,
        "density": density,
        "bulk": bulk,
        "fit": slope * heights + offset,
        "expected": expected * (surface - heights),
        "surface": surface,
    }
    return Result(NAME, "", figures, "", series=series, plot=plot)


def plot(result: Result, figure) -> None:
    s = result.series
    left, right = figure.subplots(1, 2)
    g_line = s["expected"]
    left.plot(s["pressure"], s["heights"], ".", label="reflow (mean over width and time)")
    left.plot(s["fit"][s["bulk"]], s["heights"][s["bulk"]], "-", label="least-squares fit in the bulk")
    left.plot(g_line, s["heights"], "--", color="0.4", label="ρ0 g (surface − y)")
    left.axhline(s["surface"], color="0.7", linewidth=0.8)
    left.set_xlabel("pressure (EOS of the kernel density)")
    left.set_ylabel("height above the floor (cells)")
    left.set_title(f"pressure: slope error {result['slope error']:.1%}, G = {result['G/(ρ0 g)']:.3f} ρ0 g")
    left.legend(fontsize=8)
    right.plot(s["density"], s["heights"], ".-")
    right.axvline(1.0, color="0.6", linewidth=0.8)
    right.set_xlabel("kernel density / ρ0")
    right.set_title(f"density; residual speed {result['residual speed/sqrt(gD)']:.2%} of sqrt(gD)")
    for ax in (left, right):
        ax.grid(alpha=0.3)
