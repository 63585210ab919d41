"""``reflow run``: a scene file (or a built-in scene) headless, with its outputs."""

from __future__ import annotations

from pathlib import Path

from ..scene.schema import MAX_STEPS
from .arguments import int_in, scene_size


def register(commands) -> None:
    parser = commands.add_parser(
        "run",
        help="run a scene file or a built-in scene headless, writing its outputs",
        description="Run a scene (a TOML file, or a built-in name from `reflow scenes`) headless. "
        "Outputs (video, frames, diagnostics, checkpoints) are those the scene's [output] names.",
    )
    parser.add_argument("scene", nargs="?", help="scene file or built-in name (optional with --resume)")
    parser.add_argument(
        "--resume",
        metavar="CHECKPOINT",
        help="continue from a checkpoint: a .npz, or the folder of one written under MPI",
    )
    parser.add_argument(
        "--steps", type=int_in(1, MAX_STEPS), help="total steps to reach (default: the scene's [run] steps)"
    )
    parser.add_argument("--size", type=scene_size, metavar="WxH[xD]", help="override the grid size (WxHxD in 3D)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(run=run)


def _check(args) -> None:
    if args.scene is None and args.resume is None:
        raise ValueError("a scene is missing: give a scene file or built-in name, or --resume CHECKPOINT")
    if args.resume is not None and not args.resume.strip():
        raise ValueError(
            f"resume = {args.resume!r} is not allowed: give a checkpoint file (.npz), or a checkpoint folder of an MPI run"
        )
    if args.resume is not None and args.size is not None:
        raise ValueError(
            f"size = {'x'.join(map(str, args.size))} is not allowed with --resume: the checkpoint holds its grid"
        )


def run(args) -> int:
    from ..io.checkpoint import describe_grid, load
    from ..io.diagnostics import ledger_origin, mass_summary
    from ..parallel.devices import launched_rank, launched_ranks
    from ..scene import build, resolve
    from ..scene.run import resumed_scene
    from ..scene.run import run as run_scene

    try:
        _check(args)
    except ValueError:
        if launched_rank() != 0:  # under mpiexec every rank refuses alike: the root says why, once
            return 2
        raise
    distributed_checkpoint = args.resume is not None and Path(args.resume).is_dir()  # saved under MPI
    if launched_ranks() > 1 or distributed_checkpoint:  # mpiexec -n K reflow run ...: one grid split between the ranks
        from ..parallel.run import run as run_distributed

        return run_distributed(args)
    if args.resume is not None:
        sim = load(args.resume)
        scene = resumed_scene(sim, resolve(args.scene) if args.scene else None, args.resume)
        if not args.quiet:
            print(f"resuming {describe_grid(sim.grid_size)} grid at step {sim.step_count} from {args.resume}")
    else:
        scene = resolve(args.scene)
        sim = build(scene, size=args.size)
    mass0 = ledger_origin(sim)
    since = f" since step {sim.step_count}" if sim.step_count else ""  # a checkpoint holds no earlier mass
    d = run_scene(sim, scene, args.steps, progress=not args.quiet)
    print(
        f"{scene.name}: {sim.step_count} steps on {'x'.join(map(str, sim.grid_size))} ({sim.ctx.info['GL_RENDERER']}); "
        f"{mass_summary(d, mass0)}{since}"
    )
    return 0
