"""Running a scene headless: step in chunks between outputs, never reading back inside a chunk."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import warnings
from pathlib import Path

from tqdm import tqdm

from ..io import FrameWriter, upscale
from ..io.checkpoint import CheckpointSeries
from ..io.diagnostics import DiagnosticsLog
from ..io.export import NpzFrames, VtkFrames
from ..io.video import check_frame_size, frame_size, resumed_png, resumed_video_path, video_kind
from ..sim import Simulation
from .schema import Scene


def run(sim: Simulation, scene: Scene, steps: int | None = None, *, progress: bool = True) -> dict:
    """Advance ``sim`` to ``steps`` (default: the scene's run length) in total, writing the
    scene's outputs on their schedules. Returns the final diagnostics."""
    target = steps_to_reach(sim, scene, steps)
    outputs = scene.outputs
    scene.check_output_paths()
    with contextlib.ExitStack() as stack:
        every: list[tuple[int, callable]] = []
        if outputs.video is not None:
            video = outputs.video
            file = video.file
            kind = video_kind("output.video.file", file)
            if sim.step_count > 0 and kind != "png":
                file = resumed_video_path(file, sim.step_count)
            if kind != "png":  # frames the video cannot hold, refused now rather than at the first frame
                height, width = (side * video.scale for side in sim.render(video.mode, origin="upper").shape[:2])
                width, height = frame_size(kind, width, height)  # H.264 frames have even sides
                try:
                    check_frame_size(kind, "output.video.file", file, width, height)
                except ValueError as error:
                    raise ValueError(f"{scene.name}: {error}") from None
            warn_if_never(
                scene, f"output.video.file = {str(file)!r} gets no frame", video.every, sim.step_count, target
            )
            first, short = resumed_png(Path(file), sim.step_count, video.every) if kind == "png" else (0, False)
            warn_if_short(scene, f"output.video.file = {str(file)!r}", short, sim.step_count)
            writer = stack.enter_context(FrameWriter(file, fps=video.fps, name="output.video.file", first=first))
            every.append(
                (
                    video.every,
                    lambda: writer.append(upscale(sim.render(video.mode, origin="upper"), video.scale), sim.step_count),
                )
            )
        for i, frames in enumerate(outputs.frames):
            what = f"output.frames[{i}].folder = {str(frames.folder)!r} gets no frame"
            warn_if_never(scene, what, frames.every, sim.step_count, target)
            kind = NpzFrames if frames.format == "npz" else VtkFrames
            first, short = kind.resumed(frames.folder, sim, frames.every)  # a resumed run continues the earlier frames
            warn_if_short(scene, f"output.frames[{i}].folder = {str(frames.folder)!r}", short, sim.step_count)
            writer_of_frames = stack.enter_context(kind(frames.folder, frames.fields, first=first))
            every.append((frames.every, lambda w=writer_of_frames: w.write(sim)))
        if outputs.diagnostics is not None:
            log = stack.enter_context(
                DiagnosticsLog(
                    outputs.diagnostics.file,
                    tolerance=outputs.diagnostics.tolerance,
                    resume_at=sim.step_count if sim.step_count > 0 else None,  # a resumed run continues its log
                    dimensions=sim.dimensions,
                )
            )
            what = f"output.diagnostics.file = {str(outputs.diagnostics.file)!r}"
            warn_if_short(scene, what, log.stops_short(outputs.diagnostics.every), sim.step_count)
            warn_of_killed_rows(scene, what, log, sim.step_count)
            # a resumed run logs the steps that a run which never stopped logs
            if sim.step_count % outputs.diagnostics.every == 0:
                log.record(sim)
            every.append((outputs.diagnostics.every, lambda: log.record(sim)))
        if outputs.checkpoints is not None:
            checkpoints = outputs.checkpoints
            what = f"output.checkpoints.folder = {str(checkpoints.folder)!r} gets no checkpoint"
            warn_if_never(scene, what, checkpoints.every, sim.step_count, target)
            series = CheckpointSeries(checkpoints.folder, checkpoints.keep, since=sim.step_count)
            every.append((outputs.checkpoints.every, lambda: series.save(sim)))
        bar = stack.enter_context(
            tqdm(
                total=target,
                initial=min(sim.step_count, target),
                desc=scene.name,
                unit="step",
                disable=not progress or None,
            )
        )
        advance(sim, target, every, bar)
    return sim.diagnostics()


#: What a scene says of the physics: a resumed run must be of the same.
PHYSICS = ("units", "params", "fluid", "sources", "sinks", "obstacles", "force")


def _same(value):
    """``value`` (a part of a scene) in a form equal for equal physics: its files by their contents, so
    that a scene read by a relative path, or a copy of its folder, and the scene saved in a checkpoint
    compare equal."""
    if dataclasses.is_dataclass(value):
        return tuple((f.name, _same(getattr(value, f.name))) for f in dataclasses.fields(value))
    if isinstance(value, (tuple, list)):
        return tuple(_same(item) for item in value)
    if isinstance(value, Path):  # a picture or mask: the same contents, wherever the file is
        return hashlib.sha256(value.read_bytes()).hexdigest() if value.is_file() else value.resolve()
    return value


def warn_if_never(scene: Scene, what: str, every: int, step: int, target: int) -> None:
    """Warn that an output written every ``every`` steps gets nothing between ``step`` and ``target``."""
    if target // every <= step // every:
        warnings.warn(
            f"{scene.name}: {what}: its first is due at step {(step // every + 1) * every}, after the run's "
            f"last, {target}",
            stacklevel=3,
        )


def warn_if_short(scene: Scene, what: str, short: bool, step: int) -> None:
    """Warn that the frames or rows that a run resumed at ``step`` continues, ``what``'s, stop short of
    that step (:meth:`reflow.io.export.NpzFrames.stops_short`, :meth:`DiagnosticsLog.stops_short`)."""
    if short:
        warnings.warn(
            f"{scene.name}: {what} stops short of the checkpoint's step {step}: what a run that never stopped "
            "wrote between is missing (a run interrupted before that step, or another run's outputs; a killed "
            "run's log rows are in a hidden .partial file beside the log)",
            stacklevel=3,
        )


def warn_of_killed_rows(scene: Scene, what: str, log: DiagnosticsLog, step: int) -> None:
    """Warn that a run resumed at ``step`` starts a new log where a killed run left its rows hidden."""
    if step > 0 and (rows := log.killed_rows()):
        warnings.warn(
            f"{scene.name}: {what} is missing, and {str(rows[-1])!r} beside it holds the rows of a run killed "
            f"before it wrote the log: rename it to the log's name to continue that log; this run's starts at "
            f"step {step}",
            stacklevel=3,
        )


def steps_to_reach(sim, scene: Scene, steps: int | None) -> int:
    """The step a run of ``scene`` ends at: ``steps``, or the scene's; refused if ``sim`` (resumed
    from a checkpoint) is there already, before an output is opened (a log would lose its later rows)."""
    target = scene.steps if steps is None else steps
    if sim.step_count >= target:
        name = "steps" if steps is not None else f"{scene.name}: run.steps"
        raise ValueError(
            f"{name} = {target} is not allowed: the run is at step {sim.step_count} already; give a later step to reach"
        )
    return target


def resumed_scene(sim, scene: Scene | None, checkpoint) -> Scene:
    """The scene that a run resumed from ``checkpoint`` into ``sim`` continues: ``scene``, or the
    one the checkpoint holds; refused if it is not the same grid's. Kept as ``sim.scene``."""
    from ..io.checkpoint import describe_grid

    given = scene is not None
    if scene is None:
        scene = sim.scene
        if scene is None:
            raise ValueError(
                f"checkpoint = {str(checkpoint)!r} is not allowed without a scene: it holds none, or its "
                "scene did not load (the warning above says why): restore what it names, or give a scene file"
            )
    if scene.dimensions != sim.dimensions:
        raise ValueError(
            f"checkpoint = {str(checkpoint)!r} is not allowed with {scene.name}: it holds a "
            f"{describe_grid(sim.grid_size)} grid, the scene is {scene.dimensions}D"
        )
    saved = sim.scene.grid_size if sim.scene is not None else sim.grid_size  # a --size run keeps its scene's
    if scene.grid_size != saved:
        raise ValueError(
            f"checkpoint = {str(checkpoint)!r} is not allowed with {scene.name}: it holds a run of a "
            f"{describe_grid(saved)} scene, the scene is {describe_grid(scene.grid_size)}"
        )
    if sim.scene is not None:
        differ = [name for name in PHYSICS if _same(getattr(scene, name)) != _same(getattr(sim.scene, name))]
    else:  # saved by the API without a scene: only the parameters are known
        differ = ["params"] if scene.params.replace(dim=sim.dimensions) != sim.params else []
    saved = sim.scene.obstacle_digests if sim.scene is not None else None
    if given and not differ and saved is not None and tuple(saved) != scene.obstacle_files():
        differ = ["obstacles (a picture or mask of theirs is another now)"]
    if differ:
        raise ValueError(
            f"checkpoint = {str(checkpoint)!r} is not allowed with {scene.name}: its run has other "
            f"{', '.join(differ)} than the scene, and a resumed run keeps the checkpoint's; resume with "
            "the scene it was saved with (or none), changing only [run] and [output]"
        )
    sim.scene = scene
    return scene


def advance(sim, target: int, every: list[tuple[int, callable]], bar) -> None:
    """Step ``sim`` to step ``target`` in chunks that end where an output of ``every`` (its period,
    its writer) is due, calling the writers due; ``bar`` counts the steps."""
    while sim.step_count < target:
        chunk = min([target - sim.step_count] + [n - sim.step_count % n for n, _ in every])
        sim.step(chunk)
        bar.update(chunk)
        for n, write in every:
            if sim.step_count % n == 0:
                write()
