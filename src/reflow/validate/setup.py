"""The parameters the hydrostatic, dam-break and resolution cases share, and why.

Everything is in the grid's units (cells, and the time that ``dt`` advances). The column is
``a`` cells high; gravity follows from the Mach number the flow is allowed:

- the speed of sound is ``c = sqrt(k λ / ρ0)`` (Tait), and it is bounded by the stencil: a
  pressure signal crosses at most ``R - r`` cells a step, so ``c dt`` must stay below that;
- a collapsing column never runs faster than Ritter's frictionless front ``2 sqrt(g a)``, so
  ``g = (Ma c / 2)² / a`` keeps every speed of the flow below ``Ma c``.

The other choices, and what they were chosen on (``docs/validation.md`` has the numbers):

- the 5×5 stencil (``R = 2``): on the 3×3 one (the thesis's) a block of fluid at rest starts
  to boil within a few hundred steps even without gravity, and its discrete pressure gradient
  is 0.56 of the true one (0.95 on the 5×5 stencil);
- ``k = 0.25``, ``λ = 1`` (reflow's defaults): ``c = 0.5`` cells a step, well inside the 5×5
  stencil's reach ``R - r = 1.6``; ``k = 1`` is noisier;
- ``ν = 0.3`` cells² a unit time, chosen on the hydrostatic case and not on the dam break:
  the column at rest's residual speed falls from 7.7 % of ``sqrt(gD)`` at ``ν = 0.05`` to
  1.6 % at 0.3 and 1.4 % at 0.4 (with tension kept, below), and the column blows up past
  0.54, the lattice's stability limit that ``Params`` now enforces with a margin (0.486);
  0.3 keeps well below that edge; with the pressure clipped the column at rest passes its
  tolerances from 0.2 on, and 0.3 keeps a margin from there;
- ``dt = 1``: reflow's default;
- the box's half-width ``r``: 0.49 (reflow's default, the widest that walls allow) for the
  collapsing column, 0.4 for the column at rest. With ``r = 0.4`` a particle moves up to 0.1 of
  a cell before any of its mass leaves its cell, so a column at rest stays quiet, but in a
  collapse the mass gathers in clumps with empty cells between them (the kernel density of
  such a clump is below ``ρ0``, so its clipped pressure is zero and nothing spreads it), and
  the front runs further ahead of the data with every doubling of the column. With
  ``r = 0.49`` mass leaves a cell at the least motion: the collapse converges under
  refinement (at a fixed Reynolds number, see the resolution case), and the column at rest is
  noisier;
- negative pressure clipped (``p = max(p, 0)``): the kernel density is deficient at a free
  surface, and Tait's equation turns the deficit into a tension proportional to ``k``, which
  kept the column at rest boiling (1.6 % of ``sqrt(gD)``, a pressure slope 26 % too steep);
  clipped, it comes to rest (0.34 %, slope 0.9 % shallow).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..sim.params import Params


@dataclass(frozen=True)
class Physics:
    """The physical and numerical choices of a case: the Mach number the flow is designed for
    and the parameters that are not derived from it."""

    mach: float = 0.1
    stiffness: float = 0.25
    exponent: float = 1.0
    viscosity: float = 0.3
    stencil_radius: int = 2
    diffusion_radius: float = 0.49
    dt: float = 1.0
    negative_pressure: str = "clip"

    def params(self, column: float) -> Params:
        """The parameters for a column ``column`` cells high."""
        base = Params(
            dt=self.dt,
            stencil_radius=self.stencil_radius,
            diffusion_radius=self.diffusion_radius,
            stiffness=self.stiffness,
            exponent=self.exponent,
            viscosity=self.viscosity,
            negative_pressure=self.negative_pressure,
            gravity=(0.0, 0.0),
        )
        return base.replace(gravity=(0.0, -gravity(base, self.mach, column)))


def gravity(params: Params, mach: float, column: float) -> float:
    """``g`` such that Ritter's front speed ``2 sqrt(g a)`` is ``mach`` times the speed of sound."""
    return (mach * params.speed_of_sound / 2.0) ** 2 / column


#: The choices for the column at rest (the hydrostatic case; see the module's docstring).
AT_REST = Physics(diffusion_radius=0.4)
#: The choices for the collapsing column (the dam-break and resolution cases).
COLLAPSE = Physics()
