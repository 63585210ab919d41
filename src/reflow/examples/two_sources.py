"""The thesis's experiment through the API: a green and a blue jet into a closed box, here
around a round obstacle."""

import reflow
from reflow.examples import main
from reflow.scene import sdf

WIDTH, HEIGHT = 256, 192


def make(ctx=None) -> reflow.Simulation:
    sim = reflow.Simulation(WIDTH, HEIGHT, ctx=ctx)  # reflow's defaults: 3x3 stencil, gravity (0, -0.004)
    centres = sdf.cell_centres(sim.shape)
    sim.set_obstacles(sdf.inside(sdf.sphere(centres, (WIDTH / 2, HEIGHT * 0.35), radius=HEIGHT * 0.12)))
    sim.add_source((0.15 * WIDTH, 0.6 * HEIGHT), 5, velocity=(0.4, 0.0), colour=(0.15, 0.85, 0.3))
    sim.add_source((0.85 * WIDTH, 0.6 * HEIGHT), 5, velocity=(-0.4, 0.0), colour=(0.15, 0.35, 1.0))
    return sim


if __name__ == "__main__":
    raise SystemExit(main(make, "two_sources", steps_per_frame=6))
