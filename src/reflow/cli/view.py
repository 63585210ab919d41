"""``reflow view``: the interactive viewer in a window."""

from __future__ import annotations

from .arguments import grid_size, int_in, positive_int, scene_size

DEFAULT_PIXELS_PER_CELL = 3  # --grid window's


def register(commands) -> None:
    parser = commands.add_parser(
        "view",
        help="open a window and play with the fluid (mouse, keys, a live panel)",
        description="Open a window that runs a scene on the GPU and draws it straight from the GPU's buffers. "
        "Left drag pushes the fluid, Shift + left drag paints it, right drag draws obstacles (Shift: erases), "
        "scroll sizes the brush; Space pauses, H lists the keys. Needs a display and the viewer extra "
        "(pip install 'reflow[viewer]').",
    )
    parser.add_argument(
        "source",
        nargs="?",
        default="two-sources",
        help="a scene file, a built-in scene (reflow scenes), or an image, which becomes coloured fluid "
        "(default: two-sources)",
    )
    parser.add_argument("--obstacles", action="store_true", help="the image's dark pixels become obstacles in a jet")
    parser.add_argument(
        "--size", type=scene_size, metavar="WxH[xD]", help="grid size (default: the scene's; WxHxD for a 3D scene)"
    )
    parser.add_argument("--width", type=positive_int, help="grid width for an image (default 256)")
    parser.add_argument(
        "--grid",
        choices=("fixed", "window"),
        default="fixed",
        help="fixed: the grid keeps its size, scaled and letterboxed into the window; window: the grid follows "
        "the window's size (rebuilt when it changes)",
    )
    parser.add_argument(
        "--pixels-per-cell",
        type=positive_int,
        default=None,
        help=f"with --grid window: pixels a cell (default {DEFAULT_PIXELS_PER_CELL})",
    )
    parser.add_argument("--window", type=grid_size, metavar="WxH", help="window size (default: fits the screen)")
    parser.add_argument("--steps-per-frame", type=positive_int, default=4, help="steps each frame (default 4; + / -)")
    parser.add_argument("--vsync", action="store_true", help="wait for the screen's refresh (default: off)")
    parser.add_argument("--record", metavar="OUT", help="record what the window shows: .mp4, .gif or folder/")
    parser.add_argument(
        "--record-fps", type=int_in(1, 240), default=30, help="frames per second of the recording (default 30)"
    )
    parser.add_argument("--no-panel", action="store_true", help="start with the panel hidden (Tab shows it)")
    parser.add_argument("--screenshots", default=".", metavar="FOLDER", help="where S saves PNGs (default: here)")
    parser.add_argument(
        "--checkpoints",
        default="checkpoints",
        metavar="FOLDER",
        help="where C saves checkpoints (default: checkpoints)",
    )
    parser.add_argument(
        "--checkpoint-every", type=positive_int, default=1000, help="steps between checkpoints (default: 1000)"
    )
    parser.add_argument("--frames", type=positive_int, help="quit after this many frames")
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..render.shading import MAX_PICTURE_SIDE
    from ..viewer.app import Viewer

    if args.window is not None and max(args.window) > MAX_PICTURE_SIDE:
        window = "x".join(map(str, args.window))
        raise ValueError(f"window = {window} is not allowed: its sides must lie in [1, {MAX_PICTURE_SIDE}]")
    if args.pixels_per_cell is not None and args.grid != "window":
        raise ValueError(
            f"pixels-per-cell = {args.pixels_per_cell} is not allowed with --grid {args.grid}: it sets the grid "
            "of --grid window; a fixed grid is scaled into the window"
        )

    viewer = Viewer(
        args.source,
        size=args.size,
        width=args.width,
        obstacles=args.obstacles,
        grid=args.grid,
        pixels_per_cell=args.pixels_per_cell or DEFAULT_PIXELS_PER_CELL,
        window_size=args.window,
        steps_per_frame=args.steps_per_frame,
        vsync=args.vsync,
        record=args.record,
        record_fps=args.record_fps,
        panel=not args.no_panel,
        screenshots=args.screenshots,
        checkpoints=args.checkpoints,
        checkpoint_every=args.checkpoint_every,
    )
    frames = viewer.run(args.frames)
    sim = viewer.sim
    print(
        f"reflow view: {frames} frames, {sim.step_count} steps of {viewer.name} on {'x'.join(map(str, sim.grid_size))}"
    )
    return 0
