"""``reflow demo``: the default scene, headless, to a video; ``--3d``: two 3D scenes."""

from __future__ import annotations

from ..render.shading import MAX_PICTURE_SIDE, RENDER_MODES, VOLUME_MODES
from .arguments import grid_size, int_in, scene_size

SCENES_2D = ("two-sources",)
SCENES_3D = ("two-sources-3d", "dam-break-3d")
#: (frames, steps between frames) unless given: a scene's video in 2D, each scene's in 3D.
DEFAULT_LENGTH = {2: (300, 6), 3: (100, 6)}
DEMO_PICTURE = (384, 384)  # 3D: the rendered picture's size (smaller than sim.render's, for a quick demo)
ORBIT_DEGREES_PER_FRAME = 0.6  # the 3D camera circles the tank slowly while the fluid moves


def register(commands) -> None:
    parser = commands.add_parser(
        "demo",
        help="render the default scene (two sources) headless to a video",
        description="Render the thesis's two-source experiment headless to a video; with --3d, the two-source "
        "experiment and a dam break in 3D, one after the other, seen by an orbiting camera.",
    )
    parser.add_argument("--3d", dest="three_d", action="store_true", help="the 3D scenes, ray-marched")
    parser.add_argument(
        "--size",
        type=scene_size,
        metavar="WxH[xD]",
        help="grid size (default 256x192; in 3D each scene's own, 48x40x32)",
    )
    parser.add_argument("--frames", type=int_in(1, 10**9), help="frames to render (default 300; 100 a scene in 3D)")
    parser.add_argument("--steps-per-frame", type=int_in(1, 10**6), help="steps between frames (default 6)")
    parser.add_argument(
        "--out",
        help="output: .mp4, .gif, or a folder for PNG frames (default reflow-demo.mp4, reflow-demo-3d.mp4 in 3D)",
    )
    parser.add_argument("--mode", choices=RENDER_MODES, default="colour", help="what to draw (3D: not vorticity)")
    parser.add_argument("--picture", type=grid_size, metavar="WxH", help="3D: the picture's size (default 384x384)")
    parser.add_argument("--scale", type=int_in(1, 64), default=1, help="integer upscaling of each frame (default 1)")
    parser.add_argument("--fps", type=int_in(1, 240), default=30, help="frames per second of the video (default 30)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def _check(args, dims: int) -> None:
    if args.size is not None and len(args.size) != dims:
        shape = "WxHxD" if dims == 3 else "WxH (or give --3d)"
        raise ValueError(f"size = {'x'.join(map(str, args.size))} is not allowed: the demo is {dims}D, give {shape}")
    if dims == 3 and args.mode not in VOLUME_MODES:
        raise ValueError(f"mode = {args.mode!r} is not allowed in 3D: choose one of {', '.join(VOLUME_MODES)}")
    if args.picture is not None and dims == 2:
        raise ValueError(
            "picture = {} is not allowed without --3d: a 2D demo draws a pixel a cell; use --scale".format(
                "x".join(map(str, args.picture))
            )
        )
    if args.out is not None:
        from ..io.video import check_video_path

        check_video_path("--out", args.out)
    if dims == 3 and args.picture is not None and max(args.picture) > MAX_PICTURE_SIDE:
        picture = "x".join(map(str, args.picture))
        raise ValueError(f"picture = {picture} is not allowed: its sides must lie in [1, {MAX_PICTURE_SIDE}]")


def run(args) -> int:
    from tqdm import tqdm

    from ..io import FrameWriter, upscale
    from ..io.diagnostics import ledger_origin, mass_summary
    from ..render import Camera
    from ..scene import build, resolve

    dims = 3 if args.three_d else 2
    _check(args, dims)
    frames, steps_per_frame = DEFAULT_LENGTH[dims]
    frames, steps_per_frame = args.frames or frames, args.steps_per_frame or steps_per_frame
    out = args.out or ("reflow-demo-3d.mp4" if dims == 3 else "reflow-demo.mp4")
    size = args.size or ((256, 192) if dims == 2 else None)
    scenes = SCENES_3D if dims == 3 else SCENES_2D
    camera = Camera(azimuth=25.0, elevation=20.0)
    with (
        FrameWriter(out, fps=args.fps, name="--out") as writer,
        tqdm(total=frames * len(scenes), desc="reflow demo", unit="frame", disable=True if args.quiet else None) as bar,
    ):
        for name in scenes:
            try:
                sim = build(resolve(name), size=size)
            except ValueError as error:  # a --size too small for the scene
                if args.size is None:
                    raise
                raise ValueError(f"--size = {'x'.join(map(str, args.size))} is not allowed: {error}") from None
            mass0 = ledger_origin(sim)
            for frame in range(frames):
                sim.step(steps_per_frame)
                if dims == 2:
                    picture = sim.render(args.mode, origin="upper")
                else:
                    view = camera.replace(azimuth=(camera.azimuth + ORBIT_DEGREES_PER_FRAME * frame) % 360.0)
                    picture = sim.render(args.mode, origin="upper", camera=view, size=args.picture or DEMO_PICTURE)
                writer.append(upscale(picture, args.scale))
                bar.update()
            print(
                f"{name}: {' x '.join(map(str, sim.grid_size))} grid, {sim.step_count} steps on "
                f"{sim.ctx.info['GL_RENDERER']}; {mass_summary(sim.diagnostics(), mass0)}"
            )
            sim.release()
    print(f"wrote {out}: {writer.frames} frames of {'x'.join(map(str, writer.size))}")
    return 0
