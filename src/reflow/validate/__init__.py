"""Physical validation: cases that compare reflow with known answers.

Each case is a module with ``run(size) -> Result`` (``size`` is ``"small"``, for the tests,
``"full"``, for the figures in ``docs/validation.md``, or ``"large"``, four times the column,
for a GPU); :data:`CASES` lists them in the order ``reflow validate`` runs them.
"""

from __future__ import annotations

from . import budget, dam_break, hydrostatic, resolution
from .common import SIZES, Figure, Result, Units

CASES = {module.NAME: module for module in (hydrostatic, dam_break, budget, resolution)}

__all__ = ["CASES", "SIZES", "Figure", "Result", "Units", "case", "run"]


def case(name: str):
    """The module of the case ``name``."""
    if name not in CASES:
        raise ValueError(f"case = {name!r} is not allowed: choose from {', '.join(CASES)}")
    return CASES[name]


def run(name: str, size: str = "full") -> Result:
    """Run the case ``name`` at ``size``."""
    return case(name).run(size)
