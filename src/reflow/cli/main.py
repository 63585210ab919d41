"""``reflow demo`` and ``reflow info``."""

from __future__ import annotations

import argparse
import sys

from .. import __version__


def grid_size(text: str) -> tuple[int, int]:
    """Parse ``WxH``."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise argparse.ArgumentTypeError(f"size = {text!r} is not allowed: expected WIDTHxHEIGHT, e.g. 256x192")
    width, height = (int(p) for p in parts)
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size = {text!r} is not allowed: both sides must be >= 1")
    return width, height


def positive_int(text: str) -> int:
    if not text.strip().isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected an integer >= 1")
    return int(text)


def cmd_info(args) -> int:
    from ..gpu import device_info

    info = device_info()
    gib = info["memory_bytes"] / 2**30
    width, height = info["largest_grid"]
    print(f"renderer        {info['renderer']}")
    print(f"vendor          {info['vendor']}")
    print(f"OpenGL          {info['version']}")
    print(f"software        {'yes' if info['software'] else 'no'}")
    print(f"memory          {gib:.1f} GiB ({info['memory_source']})")
    print(f"storage buffer  {info['max_storage_block_bytes'] / 2**20:.0f} MiB at most")
    print(
        f"largest grid    {width} x {height} ({info['largest_cells']:,} cells at {info['bytes_per_cell']} bytes a cell)"
    )
    return 0


def cmd_demo(args) -> int:
    from tqdm import tqdm

    from ..io import FrameWriter, upscale
    from ..scene import two_sources

    width, height = args.size
    sim = two_sources(width, height)
    mass0 = sim.total_mass()
    with FrameWriter(args.out, fps=args.fps) as writer:
        for _ in tqdm(range(args.frames), desc="reflow demo", unit="frame", disable=True if args.quiet else None):
            sim.step(args.steps_per_frame)
            writer.append(upscale(sim.render(args.mode, origin="upper"), args.scale))
    d = sim.diagnostics()
    drift = d["mass"] - (mass0 + d["injected"] - d["removed"])
    print(
        f"wrote {args.out}: {writer.frames} frames of {width * args.scale}x{height * args.scale}, "
        f"{sim.step_count} steps on {sim.ctx.info['GL_RENDERER']}; mass {d['mass']:.6g} "
        f"(injected {d['injected']:.6g}, accounting error {drift:.2e})"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="reflow", description="A mass-conserving SPH fluid on the GPU (GLSL compute shaders)."
    )
    parser.add_argument("--version", action="version", version=f"reflow {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = commands.add_parser(
        "demo",
        help="render the default scene (two sources) headless to a video",
        description="Render the thesis's two-source experiment headless to a video.",
    )
    demo.add_argument("--size", type=grid_size, default=(256, 192), metavar="WxH", help="grid size (default 256x192)")
    demo.add_argument("--frames", type=positive_int, default=300, help="frames to render (default 300)")
    demo.add_argument(
        "--steps-per-frame", type=positive_int, default=6, help="simulation steps between frames (default 6)"
    )
    demo.add_argument(
        "--out",
        default="reflow-demo.mp4",
        help="output: .mp4, .gif, or a folder for PNG frames (default reflow-demo.mp4)",
    )
    demo.add_argument(
        "--mode", choices=("colour", "density", "speed"), default="colour", help="what to draw (default colour)"
    )
    demo.add_argument("--scale", type=positive_int, default=1, help="integer upscaling of each frame (default 1)")
    demo.add_argument("--fps", type=positive_int, default=30, help="frames per second of the video (default 30)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(run=cmd_demo)

    info = commands.add_parser(
        "info",
        help="print the GPU, OpenGL version and the largest grid that fits",
        description="Print the OpenGL renderer reflow uses and what fits on it.",
    )
    info.set_defaults(run=cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    from ..gpu import GLUnavailableError

    try:
        return args.run(args)
    except (GLUnavailableError, ValueError) as error:
        print(f"reflow {args.command}: error: {error}", file=sys.stderr)
        return 2
