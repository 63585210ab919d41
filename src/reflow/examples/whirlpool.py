"""A whirlpool: a box full of fluid in coloured sectors and a swirling force field of one's own
(set_force_field). The sectors wind into a spiral around the eye that the swirl flings open,
and a drain at the centre (a sink) takes what reaches it; the mass ledger counts it."""

import numpy as np

import reflow
from reflow.examples import main
from reflow.scene import sdf

SIDE = 256
SWIRL = 0.0005  # peak tangential acceleration, cells per unit time squared
CORE = 12.0  # radius within which the swirl falls to zero at the centre, cells
DRAIN_RATE = 2.0  # mass a step
SECTORS = np.array([[0.95, 0.3, 0.2], [0.95, 0.8, 0.2], [0.3, 0.85, 0.4], [0.2, 0.5, 0.95]])


def swirl_field(shape: tuple[int, int]) -> np.ndarray:
    """(H, W, 2): counter-clockwise acceleration about the centre, growing out to CORE and falling off
    as 1/r beyond it, like a Rankine vortex's velocity."""
    offset = sdf.cell_centres(shape) - np.array(shape[::-1]) / 2
    r2 = (offset**2).sum(axis=-1, keepdims=True)
    tangent = np.stack([-offset[..., 1], offset[..., 0]], axis=-1)
    field = tangent / (r2 + CORE**2)
    return SWIRL * field / np.abs(field).max()


def make(ctx=None) -> reflow.Simulation:
    sim = reflow.Simulation(SIDE, SIDE, gravity=(0.0, 0.0), ctx=ctx)
    offset = sdf.cell_centres(sim.shape) - SIDE / 2
    angle = np.arctan2(offset[..., 1], offset[..., 0])
    sector = ((angle + np.pi) / (2 * np.pi) * len(SECTORS)).astype(int) % len(SECTORS)
    sim.write(mass=np.full(sim.shape, sim.params.rest_mass), colour=SECTORS[sector])  # full, at rest
    sim.set_force_field(swirl_field(sim.shape))
    sim.add_sink((SIDE / 2, SIDE / 2), 3, rate=DRAIN_RATE)
    return sim


if __name__ == "__main__":
    raise SystemExit(main(make, "whirlpool", steps_per_frame=8))
