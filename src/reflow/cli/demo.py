"""``reflow demo``: the default scene, headless, to a video."""

from __future__ import annotations

from ..sim.simulation import RENDER_MODES
from .arguments import grid_size, positive_int


def register(commands) -> None:
    parser = commands.add_parser(
        "demo",
        help="render the default scene (two sources) headless to a video",
        description="Render the thesis's two-source experiment headless to a video.",
    )
    parser.add_argument("--size", type=grid_size, default=(256, 192), metavar="WxH", help="grid size (default 256x192)")
    parser.add_argument("--frames", type=positive_int, default=300, help="frames to render (default 300)")
    parser.add_argument("--steps-per-frame", type=positive_int, default=6, help="steps between frames (default 6)")
    parser.add_argument(
        "--out",
        default="reflow-demo.mp4",
        help="output: .mp4, .gif, or a folder for PNG frames (default reflow-demo.mp4)",
    )
    parser.add_argument("--mode", choices=RENDER_MODES, default="colour", help="what to draw")
    parser.add_argument("--scale", type=positive_int, default=1, help="integer upscaling of each frame (default 1)")
    parser.add_argument("--fps", type=positive_int, default=30, help="frames per second of the video (default 30)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    from tqdm import tqdm

    from ..io import FrameWriter, upscale
    from ..scene import build, resolve

    width, height = args.size
    sim = build(resolve("two-sources"), size=args.size)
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
