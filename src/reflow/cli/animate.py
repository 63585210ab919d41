"""``reflow animate``: a picture becomes coloured fluid and flows."""

from __future__ import annotations

from pathlib import Path

from ..io.atomic import shortened, unusable_name
from ..scene.schema import DEFAULT_STIR
from ..sim.params import MAX_MAGNITUDE
from .arguments import float_in, grid_size, int_in, positive_int


def register(commands) -> None:
    parser = commands.add_parser(
        "animate",
        help="turn an image into coloured fluid and render it flowing",
        description="Turn a picture into coloured fluid (the thesis's Figure 6) and render it to a video. "
        "Defaults: no gravity and a gentle stir.",
    )
    parser.add_argument("image", help="the picture (any format Pillow reads)")
    parser.add_argument(
        "-o",
        "--out",
        default=None,
        help="output .mp4, .gif or folder/ (default: the image's name with .mp4, in the current folder)",
    )
    grid = parser.add_mutually_exclusive_group()
    grid.add_argument(
        "--width", type=positive_int, default=256, help="grid width (default 256); the height follows the picture"
    )
    grid.add_argument("--size", type=grid_size, metavar="WxH", help="grid size (instead of --width)")
    parser.add_argument("--frames", type=int_in(1, 10**9), default=200, help="frames (default 200)")
    parser.add_argument("--steps-per-frame", type=int_in(1, 10**6), default=5, help="steps between frames (default 5)")
    parser.add_argument(
        "--stir",
        type=float_in(0.0, MAX_MAGNITUDE),
        default=None,
        help=f"peak acceleration of the stir (default {DEFAULT_STIR:g}; 0: none)",
    )
    parser.add_argument(
        "--force", metavar="FIELD.npy", help="a chosen force field instead of the stir: an (H, W, 2) acceleration array"
    )
    parser.add_argument(
        "--gravity", type=float_in(-MAX_MAGNITUDE, MAX_MAGNITUDE), default=0.0, help="downward gravity (default 0)"
    )
    parser.add_argument(
        "--mass",
        choices=("uniform", "alpha", "brightness"),
        default="uniform",
        help="where each cell's mass comes from (default uniform)",
    )
    parser.add_argument("--seed", type=int_in(0, 2**32 - 1), default=None, help="seed of the stir pattern (default 0)")
    parser.add_argument(
        "--fps", type=int_in(1, 240), default=30, help="frames per second (default 30; a GIF at most 50)"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..io.numpy_files import load_npy
    from ..io.video import check_video_path, frame_size
    from ..scene import build
    from ..scene.pictures import fluid_picture_scene, picture_grid
    from ..scene.run import run as run_scene
    from ..scene.schema import Outputs, VideoOutput

    if args.force is not None:
        for option, value in (("stir", args.stir), ("seed", args.seed)):
            if value is not None:
                raise ValueError(
                    f"{option} = {value} is not allowed with --force: the force field takes the stir's place"
                )
    image = Path(args.image)
    if problem := unusable_name(image):
        raise ValueError(f"image = {shortened(args.image)} is not allowed: {problem}")
    if not image.is_file():  # named as typed, before any scene is made of it
        raise ValueError(f"image = {args.image!r} is not allowed: {'not a file' if image.exists() else 'no such file'}")
    width, height = args.size or picture_grid(image, args.width)
    out = str(image.with_suffix(".mp4").name) if args.out is None else args.out
    kind = check_video_path("--out", out)
    if Path(out).resolve() == image.resolve():
        raise ValueError(f"--out = {out!r} is not allowed: it is the image; give the video another name")
    force = None
    if args.force is not None:
        force = load_npy(args.force, "--force")
        if force.shape != (height, width, 2):
            raise ValueError(
                f"--force = {args.force!r} is not allowed: it holds an array of shape {force.shape}; expected "
                f"(H, W, 2) = {(height, width, 2)} for the {width}x{height} grid"
            )
    try:  # what is said of the scene animate makes is said in the command's own options
        scene = fluid_picture_scene(
            image,
            width,
            height,
            stir=0.0 if args.force else DEFAULT_STIR if args.stir is None else args.stir,
            gravity=args.gravity,
            mass=args.mass,
            seed=args.seed or 0,
            steps=args.frames * args.steps_per_frame,
            outputs=Outputs(video=VideoOutput(out, every=args.steps_per_frame, fps=args.fps)),
        )
        sim = build(scene)
        scene.check_output_paths()
    except ValueError as error:
        raise ValueError(_in_options(str(error), image.name, args.image)) from None
    if force is not None:
        try:
            sim.set_force_field(force)
        except ValueError as error:
            raise ValueError(
                f"--force = {args.force!r} is not allowed: {str(error).split(' is not allowed: ', 1)[-1]}"
            ) from None
    run_scene(sim, scene, progress=not args.quiet)
    shown = frame_size(kind, width, height)  # an MP4's sides are even: its last row or column repeated
    print(f"wrote {out}: {args.frames} frames of {shown[0]}x{shown[1]} from {image}")
    return 0


#: The keys of the scene animate makes, and the options (or argument) they come from.
_OPTIONS = (
    ("fluid[0].file", "image"),
    ("fluid[0].mass", "--mass"),
    ("mass =", "--mass ="),
    ("grid:", "--width or --size:"),
    ("run.steps", "--frames x --steps-per-frame"),
    ("output.video.file", "--out"),
)


def _in_options(message: str, scene_name: str, image: str) -> str:
    """A message about the scene animate made, in the terms of its command line."""
    message = message.removeprefix(f"{scene_name}: ")
    for key, option in _OPTIONS:
        message = message.replace(key, option)
    return message.replace(f"image = {str(Path(image).resolve())!r}", f"image = {image!r}")
