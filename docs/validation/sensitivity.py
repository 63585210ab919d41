"""The sensitivity table of docs/validation.md: the dam break and the column at rest when one
choice of reflow.validate.setup changes at a time.

    python docs/validation/sensitivity.py        # about 40 minutes on llvmpipe (2 cores)

Prints Markdown tables, every row a call of the same functions ``reflow validate`` uses, then
runs the dam break with a 128-cell column and writes docs/validation/dam-break-128.png.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from reflow.validate import dam_break, hydrostatic, martin_moyce
from reflow.validate.setup import DEFAULT

COLUMN = 32

DAM_BREAK = [
    ("the validation's choices (Ma 0.1, ν 0.3, R 2, r 0.4, hydrostatic start, p ≥ 0)", {}, {}),
    ("tension kept (negative_pressure 'keep')", {"negative_pressure": "keep"}, {}),
    ("Ma 0.2", {"mach": 0.2}, {}),
    ("Ma 0.3", {"mach": 0.3}, {}),
    ("ν 0.1 (reflow's default)", {"viscosity": 0.1}, {}),
    ("settled behind a gate for 0.5 sqrt(a/g) first", {}, {"settle": 0.5}),
    ("3×3 stencil (R 1, ν 0.1)", {"stencil_radius": 1, "viscosity": 0.1}, {}),
    ("diffusion radius 0.45", {"diffusion_radius": 0.45}, {}),
    ("diffusion radius 0.49", {"diffusion_radius": 0.49}, {}),
]

HYDROSTATIC = [
    ("the validation's choices (1 % compression, ν 0.3, R 2, r 0.4, p ≥ 0)", {}),
    ("tension kept (negative_pressure 'keep')", {"negative_pressure": "keep"}),
    ("ν 0.1", {"viscosity": 0.1}),
    ("3×3 stencil (R 1, ν 0.1)", {"stencil_radius": 1, "viscosity": 0.1}),
    ("diffusion radius 0.45", {"diffusion_radius": 0.45}),
]


def main() -> int:
    print(f"Dam break, a = {COLUMN} cells (T = t sqrt(g/a); Z = x/a):\n")
    print("| change | worst front error | Z at T = 1.0 | Z at T = 2.0 | front Mach | top-cell Mach |")
    print("|---|---|---|---|---|---|")
    for label, physics, options in DAM_BREAK:
        run = dam_break.collapse(COLUMN, dataclasses.replace(DEFAULT, **physics), **options)
        _, _, rel = dam_break.errors(run)
        worst = rel[np.argmax(np.abs(rel))]
        z1, z2 = np.interp([1.0, 2.0], run.T, run.Z)
        top = run.top_speed.max() / run.c
        print(f"| {label} | {worst:+.1%} | {z1:.2f} | {z2:.2f} | {run.mach():.3f} | {top:.2f} |", flush=True)
    print(f"\nThe diffusion radius at a = {2 * COLUMN}:\n")
    for radius in (0.45, 0.49):
        run = dam_break.collapse(2 * COLUMN, dataclasses.replace(DEFAULT, diffusion_radius=radius))
        _, _, rel = dam_break.errors(run)
        worst = rel[np.argmax(np.abs(rel))]
        rms = np.sqrt(np.mean(rel**2))
        print(f"- r {radius}: worst {worst:+.1%}, rms {rms:.1%}, front Mach {run.mach():.3f}", flush=True)
    t_ref, z_ref = martin_moyce.front()
    z1, z2 = np.interp([1.0, 2.0], t_ref, z_ref)
    print(f"\nMartin & Moyce, Table 1 interpolated: Z = {z1:.2f} at T = 1.0, Z = {z2:.2f} at T = 2.0.\n")
    print("Column at rest, full size (96 × 76, 64 rows of fluid):\n")
    print("| change | G / (ρ0 g) | residual speed / sqrt(g D) | top-cell Mach |")
    print("|---|---|---|---|")
    for label, physics in HYDROSTATIC:
        result = hydrostatic.run("full", dataclasses.replace(DEFAULT, **physics))
        print(
            f"| {label} | {result['G/(ρ0 g)']:.3f} | {result['residual speed/sqrt(gD)']:.2%} | "
            f"{result['top-cell Mach']:.2f} |",
            flush=True,
        )
    print("\nThe dam break with a 128-cell column (the validation's choices, full-size tolerances):\n")
    result = dam_break.report(
        dam_break.collapse(128), "dam break, a = 128 (docs/validation/sensitivity.py)", dam_break.SIZES["full"]
    )
    print(result.line())
    _, _, rel = dam_break.errors(result.series["run"])
    print("relative errors at the table's times:", " ".join(f"{e:+.1%}" for e in rel))
    print(result.write_plot(Path(__file__).with_name("dam-break-128.png")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
