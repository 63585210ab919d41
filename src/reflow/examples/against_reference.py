"""One GPU step beside the numpy reference (reflow.sim.reference, the shaders' functions under
the same names), cell by cell: the check that every test of the shaders makes, as a program.

    python -m reflow.examples.against_reference [--stencil-radius 2] [--steps 1]
"""

import argparse

import numpy as np

import reflow
from reflow.sim import reference

TOLERANCE = 1e-5  # float32 on the GPU against float64 in numpy, after one step on O(1) values


def random_simulation(rng: np.random.Generator, stencil_radius: int, ctx=None) -> reflow.Simulation:
    """A 48 x 36 grid with fluid, random motion and obstacles in it."""
    sim = reflow.Simulation(48, 36, stencil_radius=stencil_radius, gravity=(0.0, -0.02), ctx=ctx)
    solid = rng.random(sim.shape) < 0.05
    mass = np.where(solid | (rng.random(sim.shape) < 0.3), 0.0, rng.uniform(0.2, 2.0, sim.shape))
    sim.set_obstacles(solid)
    sim.write(mass=mass, velocity=rng.uniform(-0.5, 0.5, sim.shape + (2,)), colour=rng.random(sim.shape + (3,)))
    return sim


def as_reference(sim: reflow.Simulation) -> reference.State:
    """The simulation's state as the reference's: offsets from the cell centres, float64."""
    s = sim.read()
    offset = s["position"] - reference.cell_centres(sim.shape)
    return reference.State(offset, s["velocity"], s["mass"], s["colour"], sim.obstacles)


def compare(sim: reflow.Simulation, steps: int) -> dict[str, float]:
    """The largest difference of each field after ``steps`` steps, each from the GPU's last state."""
    worst = {"mass": 0.0, "velocity": 0.0, "offset": 0.0, "colour": 0.0}
    for _ in range(steps):
        expected = reference.step(as_reference(sim), sim.params)
        sim.step()
        got = as_reference(sim)
        for name, so_far in worst.items():
            worst[name] = max(so_far, float(np.abs(getattr(got, name) - getattr(expected, name)).max()))
    return worst


def main(argv=None) -> int:
    from ..cli.arguments import Parser, int_in

    parser = Parser(
        prog="python -m reflow.examples.against_reference",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--stencil-radius", type=int, choices=(1, 2), default=1, help="1: the 3x3 stencil (default); 2: 5x5"
    )
    parser.add_argument("--steps", type=int_in(1, 10**6), default=1, help="steps compared (default 1)")
    parser.add_argument("--seed", type=int_in(0, 2**32 - 1), default=0, help="seed of the random state (default 0)")
    args = parser.parse_args(argv)
    sim = random_simulation(np.random.default_rng(args.seed), args.stencil_radius)
    worst = compare(sim, args.steps)
    print(f"{sim.ctx.info['GL_RENDERER']}, {args.steps} step(s), stencil radius {args.stencil_radius}:")
    for name, difference in worst.items():
        print(f"  {name:8s} largest difference {difference:.2e}")
    passed = max(worst.values()) <= TOLERANCE
    print(f"within {TOLERANCE:g}: {'yes' if passed else 'no'}")
    return 0 if passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
