"""Martin & Moyce (1952): the surge front of a collapsing square column of water.

J. C. Martin and W. J. Moyce, "Part IV. An experimental study of the collapse of liquid
columns on a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A 244 (882), 312-324 (1952),
doi:10.1098/rsta.1952.0006.

A column of base width ``a`` and height ``n² a`` stands against the end wall of a channel and
collapses when released; the front's distance ``x`` from the end wall is timed at fixed stations.
The paper's dimensionless variables are

    Z = x / a,        T = n t sqrt(g / a),

so for the square column (``n² = 1``, here) ``T = t sqrt(g / a)``. The ``T = t sqrt(2 g / a)``
quoted with most SPH dam breaks is the same definition for the column twice as tall as it is
wide (``n² = 2``), the case most codes reproduce.

Where the digits come from: we could not read the original paper. :data:`TABLE_1` is its Table 1
(``n² = 1``, ``a = 2¼ in``) as transcribed from the paper's text by the JALDRISHTI project
(github.com/ArpitSingh-01/JALDRISHTI, ``backend/tests/test_sph.py``), whose list labels the two
columns the other way round; we read them as (Z, T) because the first column is exactly the
half-inch stations 2¾ in, 3¼ in, ... 7¾ in divided by ``a = 2¼ in`` (11/9, 13/9, ... 31/9), and
because that reading agrees with :data:`DIGITISED`, the points TrixiParticles.jl digitised from
the same paper (``validation/dam_break_2d/exp_surge_front.csv``), to 0.05 in T. The other
reading, and ``T = t sqrt(2 g / a)`` for this column, would both make the square column's front
outrun the front of the column twice its height, and run faster than Ritter's frictionless
shallow-water bound ``2 sqrt(g a)``; with ours its top speed, ``dZ/dT`` ≈ 1.3 to 1.7, stays below 2.
"""

from __future__ import annotations

import numpy as np

#: Column base width of the tabulated experiment, in metres (2¼ in).
COLUMN_METRES = 0.05715

#: Table 1 of Martin & Moyce (1952): (Z, T) for n² = 1, a = 2¼ in, as transcribed (see above).
TABLE_1 = (
    (1.22, 0.60),
    (1.44, 0.80),
    (1.67, 0.95),
    (1.89, 1.10),
    (2.11, 1.27),
    (2.33, 1.40),
    (2.56, 1.57),
    (2.78, 1.71),
    (3.00, 1.88),
    (3.22, 2.01),
    (3.44, 2.25),
)

#: The same experiment's points digitised by TrixiParticles.jl: (T, Z).
DIGITISED = (
    (0.43012, 1.10782),
    (0.61418, 1.21800),
    (0.79556, 1.43732),
    (0.97016, 1.67128),
    (1.13698, 1.89286),
    (1.29153, 2.10882),
    (1.44156, 2.33378),
    (1.62065, 2.56436),
    (1.75728, 2.78708),
    (1.92861, 3.00078),
)


def front() -> tuple[np.ndarray, np.ndarray]:
    """Table 1 as arrays ``(T, Z)``, in time order."""
    table = np.array(TABLE_1, float)
    return table[:, 1], table[:, 0]


def digitised() -> tuple[np.ndarray, np.ndarray]:
    """The digitised points as arrays ``(T, Z)``."""
    points = np.array(DIGITISED, float)
    return points[:, 0], points[:, 1]
