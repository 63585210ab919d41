"""The sensitivity tables of docs/validation.md: the dam break and the column at rest when one
choice of reflow.validate.setup changes at a time, and the dam break under refinement.

    python docs/validation/sensitivity.py        # about 2 minutes on an H100; hours on llvmpipe

Prints Markdown tables, every row a call of the same functions ``reflow validate`` uses.
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from reflow.validate import dam_break, hydrostatic, martin_moyce
from reflow.validate.resolution import same_flow
from reflow.validate.setup import AT_REST, COLLAPSE

COLUMN = 32
#: Samples of the front a run (the validation's cases take 96).
SAMPLES = 48

DAM_BREAK = [
    ("the validation's choices (Ma 0.1, ν 0.3, R 2, r 0.49, hydrostatic start, p ≥ 0)", {}, {}),
    ('tension kept (`negative_pressure = "keep"`)', {"negative_pressure": "keep"}, {}),
    ("Ma 0.2", {"mach": 0.2}, {}),
    ("ν 0.15", {"viscosity": 0.15}, {}),
    ("ν 0.45", {"viscosity": 0.45}, {}),
    ("settled behind a gate for 0.5 √(a/g) first", {}, {"settle": 0.5}),
    ("3×3 stencil (R 1, ν 0.1)", {"stencil_radius": 1, "viscosity": 0.1}, {}),
    ("diffusion radius 0.4", {"diffusion_radius": 0.4}, {}),
]

#: Diffusion radii against the column, at the validation's fixed viscosity.
RADII = (0.4, 0.45, 0.47, 0.48, 0.49)
COLUMNS = (64, 128, 256)

#: The refinement at a fixed Reynolds number: the viscosity at the finest column.
FIXED_RE = ((0.4, 0.45, (32, 64, 128, 256)), (0.49, 0.45, (32, 64, 128, 256)))

HYDROSTATIC = [
    ("the validation's choices (1 % compression, ν 0.3, R 2, r 0.4, p ≥ 0)", {}),
    ('tension kept (`negative_pressure = "keep"`)', {"negative_pressure": "keep"}),
    ("ν 0.1", {"viscosity": 0.1}),
    ("3×3 stencil (R 1, ν 0.1)", {"stencil_radius": 1, "viscosity": 0.1}),
    ("diffusion radius 0.45", {"diffusion_radius": 0.45}),
    ("diffusion radius 0.49 (the collapse's)", {"diffusion_radius": 0.49}),
]


def front_figures(run) -> tuple[float, float]:
    """The worst (signed) and the rms relative error of a run's front against the table."""
    _, _, rel = dam_break.errors(run)
    return float(rel[np.argmax(np.abs(rel))]), float(np.sqrt(np.mean(rel**2)))


def collapse(column, physics, **options):
    run = dam_break.collapse(column, physics, samples=SAMPLES, **options)
    dam_break._RUNS.clear()  # every run once: keep the memory of the snapshots bounded
    return run


def main() -> int:
    first = collapse(8, COLLAPSE)
    print(f"Device: {first.device}\n")
    t_ref, z_ref = martin_moyce.front()
    z1, z2 = np.interp([1.0, 2.0], t_ref, z_ref)
    print(f"Dam break, a = {COLUMN} cells (Martin & Moyce: Z = {z1:.2f} at T = 1.0, {z2:.2f} at T = 2.0):\n")
    print("| change | worst front error | rms | Z at T = 1.0 | Z at T = 2.0 | front Mach | top-cell Mach |")
    print("|---|---|---|---|---|---|---|")
    for label, physics, options in DAM_BREAK:
        run = collapse(COLUMN, dataclasses.replace(COLLAPSE, **physics), **options)
        worst, rms = front_figures(run)
        at1, at2 = np.interp([1.0, 2.0], run.T, run.Z)
        top = run.top_speed.max() / run.c
        print(
            f"| {label} | {worst:+.1%} | {rms:.1%} | {at1:.2f} | {at2:.2f} | {run.mach():.3f} | {top:.2f} |", flush=True
        )

    print(f"\nThe diffusion radius against the column (ν {COLLAPSE.viscosity:g}): worst front error (rms)\n")
    print("| r | " + " | ".join(f"a = {a}" for a in COLUMNS) + " |")
    print("|---|" + "---|" * len(COLUMNS))
    for radius in RADII:
        cells = []
        for a in COLUMNS:
            worst, rms = front_figures(collapse(a, dataclasses.replace(COLLAPSE, diffusion_radius=radius)))
            cells.append(f"{worst:+.1%} ({rms:.1%})")
        print(f"| {radius:g} | " + " | ".join(cells) + " |", flush=True)

    print("\nRefinement at a fixed Reynolds number (ν = ν_finest · a / a_finest):\n")
    print("| r | ν at the finest | Re | a | worst front error | rms | Z at T = 2.0 | mean abs ΔZ to the previous a |")
    print("|---|---|---|---|---|---|---|---|")
    grid = np.linspace(0.25, dam_break.T_END, 87)
    for radius, viscosity, columns in FIXED_RE:
        physics = dataclasses.replace(COLLAPSE, diffusion_radius=radius, viscosity=viscosity)
        previous = None
        for a in columns:
            run = collapse(a, same_flow(physics, a, columns[-1]))
            worst, rms = front_figures(run)
            curve = np.interp(grid, run.T, run.Z)
            change = "" if previous is None else f"{np.abs(curve - previous).mean():.3f}"
            previous = curve
            print(
                f"| {radius:g} | {viscosity:g} | {dam_break.reynolds(run):.3g} | {a} | {worst:+.1%} | {rms:.1%} | "
                f"{np.interp(2.0, run.T, run.Z):.2f} | {change} |",
                flush=True,
            )

    print("\nColumn at rest (full: 96 × 76, 64 rows of fluid; large: 384 × 304, 256 rows):\n")
    print("| change | G / (ρ0 g), full | residual / √(g D), full | G / (ρ0 g), large | residual, large |")
    print("|---|---|---|---|---|")
    for label, physics in HYDROSTATIC:
        cells = []
        for size in ("full", "large"):
            result = hydrostatic.run(size, dataclasses.replace(AT_REST, **physics))
            cells += [f"{result['G/(ρ0 g)']:.3f}", f"{result['residual speed/sqrt(gD)']:.2%}"]
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
