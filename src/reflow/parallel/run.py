"""``mpiexec -n K reflow run scene.toml``: a scene on a grid split between K ranks.

Every rank builds the scene (the root's arrays are the ones used) and steps its slab; the
outputs are written by the root from data gathered onto it. Checkpoints are folders
``checkpoint_<step>`` (see :mod:`reflow.parallel.checkpoint`). A video needs the whole grid
drawn on one GPU, which this path does not do: such a scene is refused.
"""

from __future__ import annotations

import contextlib
import sys
import warnings
from functools import partial

from tqdm import tqdm

from ..gpu import GLUnavailableError
from ..io.atomic import os_error_text
from ..io.diagnostics import DiagnosticsLog, ledger_origin, mass_summary
from ..io.export import NpzFrames, VtkFrames
from ..scene import build, resolve
from ..scene.run import advance, resumed_scene, steps_to_reach, warn_if_never, warn_if_short, warn_of_killed_rows
from ..scene.schema import Scene


class _Gathered:
    """What an output writer reads of a simulation, gathered onto the root before the writer runs
    there alone, so that the writer makes no collective call of its own."""

    def __init__(self, sim, *, state: bool = False, diagnostics: bool = False):
        self.params, self.step_count, self.time = sim.params, sim.step_count, sim.time
        self.dimensions = sim.dimensions
        self._state = sim.read() if state else None
        self.obstacles = sim.obstacles if state else None
        self._diagnostics = sim.diagnostics() if diagnostics else None

    def read(self):
        return self._state

    def diagnostics(self):
        return self._diagnostics


def run_scene(sim, scene: Scene, steps: int | None = None, *, progress: bool = True) -> dict:
    """As :func:`reflow.scene.run.run`, for a DistributedSimulation (collective)."""
    from .checkpoint import CheckpointFolders

    target = steps_to_reach(sim, scene, steps)
    outputs = scene.outputs
    if outputs.video is not None:
        raise ValueError(
            f"{scene.name}: [output.video] is not allowed under MPI: a video draws the whole grid on one GPU; "
            "write frames instead, or run on one rank"
        )
    scene.check_output_paths()
    with contextlib.ExitStack() as stack:
        every: list[tuple[int, callable]] = []
        root = sim.rank == 0  # where warnings are said, once
        for i, frames in enumerate(outputs.frames):
            if root:
                what = f"output.frames[{i}].folder = {str(frames.folder)!r} gets no frame"
                warn_if_never(scene, what, frames.every, sim.step_count, target)
            kind = NpzFrames if frames.format == "npz" else VtkFrames

            def opened(kind=kind, frames=frames, i=i):  # on the root alone: the folder is the root's
                first, short = kind.resumed(frames.folder, sim, frames.every)  # a resumed run continues its frames
                warn_if_short(scene, f"output.frames[{i}].folder = {str(frames.folder)!r}", short, sim.step_count)
                return kind(frames.folder, frames.fields, first=first)

            writer = _opened_on_root(sim, stack, opened)
            every.append((frames.every, lambda w=writer: _on_root(sim, w, _Gathered(sim, state=True))))
        if outputs.diagnostics is not None:
            diagnostics = outputs.diagnostics
            resume_at = sim.step_count if sim.step_count > 0 else None
            log = _opened_on_root(
                sim,
                stack,
                partial(
                    DiagnosticsLog,
                    diagnostics.file,
                    tolerance=diagnostics.tolerance,
                    resume_at=resume_at,
                    dimensions=sim.dimensions,
                ),
            )

            if log is not None:
                what = f"output.diagnostics.file = {str(diagnostics.file)!r}"
                warn_if_short(scene, what, log.stops_short(diagnostics.every), sim.step_count)
                warn_of_killed_rows(scene, what, log, sim.step_count)

            def record(log=log):
                _on_root(sim, log, _Gathered(sim, diagnostics=True), "record")

            if sim.step_count % diagnostics.every == 0:  # as in reflow.scene.run
                record()
            every.append((diagnostics.every, record))
        if outputs.checkpoints is not None:
            checkpoints = outputs.checkpoints
            if root:
                what = f"output.checkpoints.folder = {str(checkpoints.folder)!r} gets no checkpoint"
                warn_if_never(scene, what, checkpoints.every, sim.step_count, target)
            series = CheckpointFolders(checkpoints.folder, checkpoints.keep, since=sim.step_count)
            every.append((checkpoints.every, lambda: series.save(sim)))
        bar = stack.enter_context(
            tqdm(total=target, initial=min(sim.step_count, target), desc=scene.name, unit="step", disable=not progress)
        )
        advance(sim, target, every, bar)
    return sim.diagnostics()


def _opened_on_root(sim, stack: contextlib.ExitStack, make):
    """``make()`` entered into ``stack`` on the root (None elsewhere); a failure stops every rank."""
    from .simulation import agree

    return agree(sim.comm, lambda: stack.enter_context(make()) if sim.rank == 0 else None)


def _on_root(sim, writer, gathered: _Gathered, method: str = "write") -> None:
    """The root's writer (None elsewhere) writes; a failure stops every rank, none left waiting."""
    from .simulation import agree

    agree(sim.comm, lambda: None if writer is None else getattr(writer, method)(gathered))


def run(args) -> int:
    """``reflow run`` on every rank; errors are printed once, by the root, and every rank exits 2."""
    try:
        from mpi4py import MPI
    except ImportError:
        print("reflow run: error: running under MPI needs mpi4py: pip install 'reflow[mpi]'", file=sys.stderr)
        return 2
    from .simulation import DistributedSimulation, StartError

    root = MPI.COMM_WORLD.rank == 0
    if not root:  # every rank builds and runs the same scene: the root says its warnings, once
        warnings.simplefilter("ignore")
    try:
        if args.resume is not None:
            sim = DistributedSimulation.load(args.resume)
            scene = resumed_scene(sim, resolve(args.scene) if args.scene else None, args.resume)
        else:
            scene = resolve(args.scene)
            sim = build(scene, size=args.size, simulation=DistributedSimulation)
        mass0 = ledger_origin(sim)
        start = sim.step_count
        d = run_scene(sim, scene, args.steps, progress=root and not args.quiet)
    except (GLUnavailableError, StartError, ValueError) as error:
        if root:
            print(f"reflow run: error: {error}", file=sys.stderr)
        return 2
    except OSError as error:  # raised on every rank (agree): said once
        if root:
            print(f"reflow run: error: {os_error_text(error)}", file=sys.stderr)
        return 1
    if root:
        since = f" since step {start}" if start else ""  # a checkpoint holds no earlier mass
        print(
            f"{scene.name}: {sim.step_count} steps on {'x'.join(map(str, sim.grid_size))} split between "
            f"{sim.ranks} rank{'s' if sim.ranks > 1 else ''} ({sim.ctx.info['GL_RENDERER']} on the root); "
            f"{mass_summary(d, mass0)}{since}"
        )
    return 0
