"""Budget: a long run of the default scene (``two-sources``), its mass ledger and its energy.

The two sources fill a closed box; nothing leaves it. At every record the ledger
``mass(t) - (mass(0) + injected - removed)`` must vanish to float rounding. Measured:

- ``ledger error``: the largest ``|mass - (mass0 + injected - removed)|`` over the records,
  relative to the mass then; tolerance 1e-5, the relative drift the diagnostics log reports
  by default (mass is float32 in every cell, the totals float64);
- ``final ledger error`` (signed, relative; information);
- ``kinetic energy``: ``sum ½ m |v|²`` at the end, and its largest value, relative to
  ``½ M v_s²`` (the energy the fluid would hold if all of it moved at the sources' speed
  ``v_s``): the history is plotted (information).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .common import Figure, Result, Timer, check_size, device, params_text

NAME = "budget"
SCENE = "two-sources"


@dataclass(frozen=True)
class Size:
    width: int
    height: int
    steps: int
    every: int
    tolerance: float = 1e-5


SIZES = {
    "small": Size(width=64, height=48, steps=2000, every=50),
    "full": Size(width=256, height=192, steps=10000, every=100),
    "large": Size(width=1024, height=768, steps=40000, every=400),
}


def run(size: str = "full") -> Result:
    from ..scene import build, resolve

    s = SIZES[check_size(size)]
    timer = Timer()
    scene = resolve(SCENE)
    sim = build(scene, size=(s.width, s.height))
    rows = []
    mass0 = None
    while True:
        d = sim.diagnostics()
        if mass0 is None:
            mass0 = d["mass"] - d["injected"] + d["removed"]
        rows.append((d["step"], d["mass"], d["injected"], d["removed"], d["kinetic_energy"]))
        if sim.step_count >= s.steps:
            break
        sim.step(min(s.every, s.steps - sim.step_count))
    data = np.array(rows, float)
    step, mass, injected, removed, energy = data.T
    ledger = mass - (mass0 + injected - removed)
    relative = ledger / np.maximum(mass, np.finfo(float).tiny)
    source_speed = max(float(np.hypot(*e.velocity)) for e in sim.emitters if e.kind == "source")
    energy_scale = 0.5 * np.maximum(mass, np.finfo(float).tiny) * source_speed**2
    figures = [
        Figure("ledger error", float(np.abs(relative[1:]).max()) if step.size > 1 else 0.0, s.tolerance, format=".2e"),
        Figure("final ledger error", float(relative[-1]), format=".2e"),
        Figure("injected", float(injected[-1]), format=".6g"),
        Figure("kinetic energy/(½ M v_s²)", float(energy[-1] / energy_scale[-1]), format=".3g"),
        Figure("peak kinetic energy/(½ M v_s²)", float((energy / energy_scale)[1:].max()), format=".3g"),
    ]
    result = Result(
        NAME,
        size,
        figures,
        device(sim),
        details={
            "params": params_text(sim.params),
            "grid": f"{s.width}x{s.height}",
            "steps": sim.step_count,
            "scene": SCENE,
            "filled": f"{sim.diagnostics()['filled_fraction']:.3f} of the cells hold fluid at the end",
        },
        series={
            "step": step,
            "mass": mass,
            "injected": injected,
            "removed": removed,
            "ledger": ledger,
            "relative": relative,
            "energy": energy,
            "energy_scale": energy_scale,
        },
        plot=plot,
    )
    d = result.details
    result.footer = f"{d['scene']} on {d['grid']}, {d['steps']} steps: {d['params']}; {d['filled']}"
    sim.release()
    result.seconds = timer.seconds
    return result


def plot(result: Result, figure) -> None:
    s = result.series
    (mass_ax, error_ax), (energy_ax, specific_ax) = figure.subplots(2, 2, sharex=True)
    mass_ax.plot(s["step"], s["mass"], label="mass in the box")
    mass_ax.plot(s["step"], s["mass"][0] + s["injected"] - s["removed"], "--", label="mass0 + injected − removed")
    mass_ax.set_title("mass and its ledger")
    mass_ax.legend(fontsize=8)
    limit = result.figure("ledger error").limit
    error_ax.axhline(limit, color="tab:red", linewidth=1, label=f"tolerance {limit:.0e}")
    error_ax.semilogy(s["step"][1:], np.maximum(np.abs(s["relative"][1:]), 1e-12), ".-", markersize=3)
    error_ax.set_title(f"|mass − ledger| / mass: worst {result['ledger error']:.2e}")
    error_ax.legend(fontsize=8)
    energy_ax.plot(s["step"], s["energy"])
    energy_ax.set_title("kinetic energy Σ ½ m |v|²")
    specific_ax.plot(s["step"], s["energy"] / s["energy_scale"])
    specific_ax.set_title("kinetic energy / (½ M v_s²)")
    for ax in (mass_ax, error_ax, energy_ax, specific_ax):
        ax.grid(alpha=0.3)
    for ax in (energy_ax, specific_ax):
        ax.set_xlabel("step")
