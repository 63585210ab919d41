"""The colour maps of the render shader and their numpy twin.

The samples are defined here only: :func:`glsl_samples` hands them to
``include/colormap.glsl`` as ``#define COLORMAP_SAMPLES``, whose ``colormap`` is the twin
of :func:`colormap`.
"""

from __future__ import annotations

import numpy as np

from ..sim.checks import choice

#: Each map sampled at 9 evenly spaced points and interpolated linearly between them;
#: the order is the shader's map index. Viridis and coolwarm are matplotlib's (coolwarm
#: is K. Moreland's diverging map: blue, a near-white grey at 0.5, red).
COLORMAPS = {
    "inferno": (
        (0.001, 0.000, 0.014),
        (0.122, 0.047, 0.282),
        (0.333, 0.059, 0.427),
        (0.533, 0.133, 0.416),
        (0.729, 0.212, 0.333),
        (0.890, 0.349, 0.200),
        (0.976, 0.549, 0.039),
        (0.976, 0.788, 0.196),
        (0.988, 1.000, 0.643),
    ),
    "viridis": (
        (0.267, 0.005, 0.329),
        (0.279, 0.175, 0.483),
        (0.230, 0.322, 0.546),
        (0.173, 0.449, 0.558),
        (0.128, 0.567, 0.551),
        (0.158, 0.684, 0.502),
        (0.369, 0.789, 0.383),
        (0.678, 0.864, 0.190),
        (0.993, 0.906, 0.144),
    ),
    "coolwarm": (
        (0.230, 0.299, 0.754),
        (0.384, 0.510, 0.918),
        (0.554, 0.690, 0.996),
        (0.724, 0.815, 0.976),
        (0.867, 0.864, 0.863),
        (0.960, 0.767, 0.674),
        (0.957, 0.598, 0.477),
        (0.865, 0.371, 0.296),
        (0.706, 0.016, 0.150),
    ),
}
COLORMAP_NAMES = tuple(COLORMAPS)
SAMPLES_EACH = 9


def glsl_samples() -> str:
    """Every map's samples, one map after another, as a GLSL ``vec3[]`` constructor."""
    vectors = (f"vec3({r!r}, {g!r}, {b!r})" for samples in COLORMAPS.values() for r, g, b in samples)
    return f"vec3[{len(COLORMAPS) * SAMPLES_EACH}](" + ", ".join(vectors) + ")"


def colormap(name: str, t) -> np.ndarray:
    """RGB in [0, 1] of map ``name`` at ``t`` (clamped to [0, 1], NaN taken as 0); shape ``t.shape + (3,)``."""
    samples = np.asarray(COLORMAPS[choice("colormap", name, COLORMAP_NAMES)], np.float64)
    x = np.clip(np.nan_to_num(np.asarray(t, np.float64), nan=0.0), 0.0, 1.0) * (SAMPLES_EACH - 1)
    i = np.minimum(x.astype(int), SAMPLES_EACH - 2)
    return samples[i] + (x - i)[..., None] * (samples[i + 1] - samples[i])
