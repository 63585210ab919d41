"""Checkpoints: the whole simulation in one ``.npz``, for exact restarts.

The file holds the raw state buffers (so a resumed run is bit-identical to an
uninterrupted one on the same device), the obstacles, the force field, the
sources and sinks with their ledgers, the brush, the step, time, parameters, scene, the
reflow version and a format version. It is read with ``allow_pickle=False``, and
written atomically: an interrupted write leaves the previous checkpoint intact.
"""

from __future__ import annotations

import dataclasses
import json
import re
import shutil
import warnings
from pathlib import Path

import numpy as np

from .. import __version__
from ..sim import Simulation
from ..sim.simulation import check_context
from .atomic import atomic_write, checked_path
from .numpy_files import DAMAGED_FILE_ERRORS, load_npz

FORMAT = "reflow-checkpoint"
FORMAT_VERSION = 1
ARRAYS = ("motion", "matter", "solid", "ledger")
#: The file that makes a folder the checkpoint of a run on several GPUs (reflow.parallel.checkpoint).
MANIFEST = "manifest.json"
RECORDS = ("params", "emitters", "step_count", "time", "removed_by_obstacles", "retired")


def save(sim: Simulation, path) -> None:
    checked_path("checkpoint", path)
    snapshot = sim.snapshot()
    scene = sim.scene
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "reflow_version": __version__,
        "width": sim.width,
        "height": sim.height,
        "depth": sim.depth,  # None in 2D
        **{key: snapshot[key] for key in RECORDS},
        "brush": snapshot["brush"],
        "time_origin": snapshot["time_origin"],
        "scene": scene_record(scene),
    }
    arrays = {key: snapshot[key] for key in ARRAYS}
    if snapshot["force_field"] is not None:
        arrays["force_field"] = snapshot["force_field"]
    with atomic_write(path) as file:
        np.savez(file, meta=np.array(json.dumps(meta)), **arrays)


def corrupt(path, why: str) -> ValueError:
    """The error of a checkpoint that cannot be used, and why."""
    return ValueError(f"checkpoint = {str(path)!r} is not allowed: {why}")


def check_version(path, record: dict, version: int) -> None:
    """Refuse the checkpoint at ``path`` whose metadata ``record`` is of a format version other than ``version``."""
    if record.get("format_version") != version:
        raise corrupt(
            path,
            f"format version {record.get('format_version')!r} (written by reflow {record.get('reflow_version')}); "
            f"this reflow {__version__} reads version {version}",
        )


def scene_record(scene) -> dict | None:
    """What a checkpoint keeps of the scene it was built from (None: none): its text, name and folder,
    and what its obstacles' pictures and masks held (a resume refuses them changed)."""
    if scene is None:
        return None
    digests = scene.obstacle_files() if scene.obstacle_digests is None else scene.obstacle_digests
    return {"text": scene.text, "name": scene.name, "base": str(Path(scene.base).resolve()), "obstacles": digests}


def restored_scene(path, record: dict | None):
    """The scene of a checkpoint's :func:`scene_record`; None, warned of, where it no longer loads
    (its images have moved: the state is all a restart needs)."""
    from ..scene import SceneError, parse_scene

    if record is None:
        return None
    try:
        scene = parse_scene(record["text"], record["name"], Path(record["base"]))
    except SceneError as error:
        warnings.warn(f"checkpoint {str(path)!r}: its scene did not load, the state did ({error})", stacklevel=3)
        return None
    digests = record.get("obstacles")  # (checkpoints written before it was kept have none)
    if isinstance(digests, list) and len(digests) == len(scene.obstacles):
        scene = dataclasses.replace(scene, obstacle_digests=tuple(digests))
    return scene


def read(path) -> tuple[dict, dict]:
    """(metadata, arrays) of a checkpoint file, checked."""
    checked_path("checkpoint", path)
    if Path(path).is_dir():
        if (Path(path) / MANIFEST).is_file():
            raise corrupt(
                path,
                "it is the checkpoint folder of a run on several GPUs, which "
                "reflow.parallel.DistributedSimulation.load (or reflow run --resume) reads",
            )
        raise corrupt(path, "it is a folder, expected an .npz file")
    try:
        with open(path, "rb") as file:
            magic = file.read(4)
    except FileNotFoundError:
        raise corrupt(path, "no such file") from None
    except OSError as error:
        raise corrupt(path, f"cannot be read ({error})") from None
    if magic != b"PK\x03\x04":
        if magic[:1] == b"\x80":
            raise corrupt(path, "it is a pickle, which reflow never loads")
        raise corrupt(path, "truncated or corrupted (not an .npz archive)")
    try:
        arrays = load_npz(path)
    except FileNotFoundError:
        raise corrupt(path, "no such file") from None
    except ValueError as error:
        if "pickle" in str(error):
            raise corrupt(path, "it holds pickled objects, which reflow never loads") from None
        raise corrupt(path, f"truncated or corrupted ({error})") from None
    except DAMAGED_FILE_ERRORS as error:
        raise corrupt(path, f"truncated or corrupted ({type(error).__name__}: {error})") from None
    if not all(isinstance(value, np.ndarray) for value in arrays.values()):  # a member whose name lost its .npy
        raise corrupt(path, "truncated or corrupted (a member is not a numpy array)")
    if "meta" not in arrays or any(key not in arrays for key in ARRAYS):
        raise corrupt(path, "not a reflow checkpoint (fields missing)")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except json.JSONDecodeError:
        raise corrupt(path, "its metadata is corrupted") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise corrupt(path, "not a reflow checkpoint")
    check_version(path, meta, FORMAT_VERSION)
    missing = [key for key in (*RECORDS, "scene") if key not in meta]
    if missing:
        raise corrupt(path, f"not a reflow checkpoint (fields missing: {', '.join(missing)})")
    scene = meta["scene"]
    if scene is not None and not (
        isinstance(scene, dict) and all(isinstance(scene.get(key), str) for key in ("text", "name", "base"))
    ):
        raise corrupt(path, "its metadata is corrupted (scene)")
    sides = grid_size(meta)
    if not all(isinstance(n, int) and not isinstance(n, bool) and n > 0 for n in sides):
        raise corrupt(path, f"its metadata is corrupted (grid {sides!r})")
    shape, dims = sides[::-1], len(sides)
    expected = {"motion": (*shape, 2 * dims), "matter": (*shape, 4), "solid": shape, "force_field": (*shape, dims)}
    for key, want in expected.items():
        if key in arrays and arrays[key].shape != want:
            raise corrupt(
                path,
                f"{key} has shape {arrays[key].shape}, expected {want} for its {describe_grid(sides)} grid",
            )
    return meta, arrays


def grid_size(meta: dict) -> tuple:
    """(width, height) or (width, height, depth) of a checkpoint's metadata (2D files have no depth)."""
    depth = meta.get("depth")
    return (meta.get("width"), meta.get("height")) + (() if depth is None else (depth,))


def describe_grid(sides) -> str:
    """``"48 x 40 x 32 (3D)"``."""
    return f"{' x '.join(map(str, sides))} ({len(sides)}D)"


def load(path, *, ctx=None) -> Simulation:
    """The simulation saved at ``path``, ready to continue; its scene (if any) as ``sim.scene``."""
    check_context(ctx)  # before the file: a bad ctx is not a bad file
    meta, arrays = read(path)
    snapshot = {key: meta[key] for key in RECORDS}
    snapshot.update(arrays)
    snapshot.setdefault("force_field", None)
    snapshot["brush"] = meta.get("brush")  # files written before the brush was kept have none
    if "time_origin" in meta:  # nor before the clock kept its origin
        snapshot["time_origin"] = meta["time_origin"]
    try:
        sim = Simulation.from_snapshot(snapshot, ctx=ctx)
    except (TypeError, KeyError, ValueError) as error:
        raise corrupt(path, f"its contents are inconsistent ({error})") from None
    sim.scene = restored_scene(path, meta["scene"])
    return sim


def continued_checkpoints(folder: Path, pattern: str, since: int) -> tuple[list[Path], list[Path]]:
    """The checkpoints ``checkpoint_<step>...`` matching ``pattern`` in ``folder``, oldest first:
    those that a series starting at step ``since`` continues (of steps at or before it), and the
    later ones, an earlier run's (or an abandoned future of a resumed one), which its first save
    replaces: a folder that mixed them would resume another run."""
    found = []
    for path in folder.glob(pattern):
        step = path.name.removeprefix("checkpoint_").split(".")[0]
        if step.isdigit():
            found.append((int(step), path))
    found.sort()
    return [path for step, path in found if step <= since], [path for step, path in found if step > since]


def later_checkpoints(folder: Path, since: int) -> list[Path]:
    """The checkpoints of steps after ``since`` in ``folder`` of one GPU (``.npz``) and of several
    (folders): a series of either kind replaces both, or its folder's newest checkpoint would
    resume another run."""
    later = continued_checkpoints(folder, "checkpoint_*", since)[1]
    ours = re.compile(r"checkpoint_\d+(\.npz)?")  # a folder named otherwise is not reflow's
    return [path for path in later if ours.fullmatch(path.name) and (path.is_file() == (path.suffix == ".npz"))]


def remove_checkpoint(path: Path) -> None:
    """Remove a checkpoint of :func:`later_checkpoints`: a file, or a folder of several GPUs' (or an
    interrupted one's)."""
    if path.is_dir():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


class CheckpointSeries:
    """Periodic checkpoints ``checkpoint_<step>.npz`` in ``folder``, keeping the newest ``keep`` of
    the series: the ones it writes, after those already there of steps at or before ``since``
    (the step it starts from: a resumed run continues its series). Checkpoints of later steps
    are removed when it has saved its first (:func:`continued_checkpoints`)."""

    def __init__(self, folder, keep: int = 3, *, since: int = 0):
        self.folder, self.keep = Path(folder), keep
        self.kept = continued_checkpoints(self.folder, "checkpoint_*.npz", since)[0]
        self._later = later_checkpoints(self.folder, since)

    def save(self, sim: Simulation) -> Path:
        path = self.folder / f"checkpoint_{sim.step_count:010d}.npz"
        save(sim, path)
        for later in self._later:
            if later != path:
                remove_checkpoint(later)
        self._later = []
        self.kept = [kept for kept in self.kept if kept != path] + [path]
        while len(self.kept) > self.keep:
            self.kept.pop(0).unlink(missing_ok=True)
        return path
