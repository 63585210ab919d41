"""A drop falls into a pool, in 3D: a sphere of fluid above a layer of it, ray-marched from the
default orbit camera (in the viewer, drag to orbit)."""

import numpy as np

import reflow
from reflow.examples import main
from reflow.scene import sdf

WIDTH, HEIGHT, DEPTH = 48, 48, 48
POOL_DEPTH = 12  # rows of fluid at rest on the floor


def make(ctx=None) -> reflow.Simulation:
    sim = reflow.Simulation(WIDTH, HEIGHT, DEPTH, gravity=(0.0, -0.01, 0.0), ctx=ctx)
    centres = sdf.cell_centres(sim.shape)
    drop = sdf.inside(sdf.sphere(centres, (WIDTH / 2, 0.7 * HEIGHT, DEPTH / 2), radius=7))
    pool = centres[..., 1] < POOL_DEPTH
    colour = np.where(drop[..., None], (0.95, 0.45, 0.15), (0.15, 0.45, 0.95))
    sim.write(mass=(drop | pool) * sim.params.rest_mass, colour=colour)  # the mass a cell holds at rest
    return sim


if __name__ == "__main__":
    raise SystemExit(main(make, "droplet_3d", steps_per_frame=4, frames=200))
