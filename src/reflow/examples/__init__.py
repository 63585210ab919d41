"""Examples: short programs written against the public API, each a make(ctx) that builds a
reflow.Simulation and a line that runs it.

    python -m reflow.examples.two_sources               # in a window (the viewer extra)
    python -m reflow.examples.two_sources --headless    # to two_sources.mp4

- two_sources: the thesis's experiment (two jets into a closed box) around an obstacle.
- whirlpool: coloured sectors wound into a spiral by a force field of one's own and a drain.
- droplet_3d: a drop falls into a pool, in 3D, ray-marched.
- against_reference: one GPU step beside the numpy reference, cell by cell.

Every example runs as a test of the repository (tests/examples).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

import moderngl

from ..sim import Simulation

Make = Callable[[moderngl.Context | None], Simulation]


def main(
    make: Make, name: str, *, steps_per_frame: int = 4, frames: int = 300, argv: Sequence[str] | None = None
) -> int:
    """Run the example ``make`` builds: in the viewer's window, or with ``--headless`` stepping
    ``steps_per_frame`` steps a frame and writing the frames to a video (``--out``)."""
    from ..cli.arguments import Parser, int_in

    parser = Parser(
        prog=f"python -m reflow.examples.{name}",
        description=sys.modules[make.__module__].__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--headless", action="store_true", help="write a video instead of opening a window")
    parser.add_argument(
        "--frames", type=int_in(1, 10**9), default=frames, help=f"frames to write headless (default {frames})"
    )
    parser.add_argument(
        "--out", default=f"{name}.mp4", help=f"headless output: .mp4, .gif or folder/ (default {name}.mp4)"
    )
    args = parser.parse_args(argv)
    if args.headless:
        from ..gpu import GLUnavailableError
        from ..io import FrameWriter
        from ..io.atomic import os_error_text
        from ..io.diagnostics import ledger_origin, mass_summary

        try:  # a bad --out is found as the writer opens, or takes its first frame
            sim = make(None)
            mass0 = ledger_origin(sim)
            with FrameWriter(args.out) as writer:
                for _ in range(args.frames):
                    sim.step(steps_per_frame)
                    writer.append(sim.render(origin="upper"))
        except (GLUnavailableError, ValueError) as error:  # as the commands say it: one line
            print(f"{name}: error: {error}", file=sys.stderr)
            return 2
        except OSError as error:
            print(f"{name}: error: {os_error_text(error)}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:  # the video so far is dropped, an earlier one kept
            print(f"{name}: interrupted", file=sys.stderr)
            return 130
        print(
            f"{name}: {sim.step_count} steps on {sim.ctx.info['GL_RENDERER']}; "
            f"{mass_summary(sim.diagnostics(), mass0)}; wrote {args.out}: {args.frames} frames"
        )
        return 0
    from ..viewer import Viewer, ViewerUnavailableError

    try:
        with Viewer(simulation=make, steps_per_frame=steps_per_frame) as viewer:
            viewer.run()
    except ViewerUnavailableError as error:
        print(f"{name}: {error} Or run it with --headless.", file=sys.stderr)
        return 2
    return 0
