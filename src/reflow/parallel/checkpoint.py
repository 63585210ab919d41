"""Checkpoints of a distributed simulation: a folder with one ``.npz`` a slab and one manifest.

Each rank writes its owned rows (the raw state, obstacles and force field, as
:mod:`reflow.io.checkpoint` keeps them), atomically, to a file named for its rows and the
save; once all have, the root writes ``manifest.json``: the grid, the slabs' files and rows,
parameters, emitters, the ledger totals of every emitter, step, time and scene, and then removes
the slabs of earlier saves. A manifest thus only names complete slabs, and a save that fails
leaves the checkpoint that was in the folder as it was.
Loading reassembles each rank's rows, halo included, from whichever slabs overlap them, so a
checkpoint loads onto any number of ranks and the run continues bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re
import secrets
from pathlib import Path

import numpy as np

from .. import __version__
from ..io.atomic import atomic_write, checked_path
from ..io.checkpoint import (
    MANIFEST,
    check_version,
    continued_checkpoints,
    corrupt,
    later_checkpoints,
    remove_checkpoint,
    restored_scene,
    scene_record,
)
from ..io.numpy_files import DAMAGED_FILE_ERRORS, load_npz
from ..sim.checks import array
from ..sim.clock import MAX_STEPS, restored_clock
from ..sim.params import MAX_MAGNITUDE
from ..sim.state import check_state, check_total_mass, restored_emitters, restored_params, restored_retired
from .simulation import ROOT, DistributedSimulation, agree

FORMAT = "reflow-distributed-checkpoint"
FORMAT_VERSION = 1
MANIFEST_KEYS = (
    "grid_size",
    "slabs",
    "params",
    "emitters",
    "ledger_totals",
    "retired",
    "removed_by_obstacles",
    "step_count",
    "time",
    "scene",
)
SCENE_KEYS = ("text", "name", "base")
SLAB_ARRAYS = ("motion", "matter", "solid")


def save(sim: DistributedSimulation, path) -> None:
    """Write ``sim`` into the folder ``path`` (collective)."""
    folder, bounds, slab = checked_path("checkpoint", path), sim.bounds, sim._slab
    motion, matter = sim._owned_raw()
    arrays = {"motion": motion, "matter": matter, "solid": slab._solid[bounds.owned]}
    if slab.force_field is not None:
        arrays["force_field"] = slab.force_field[bounds.owned]
    # Files of this save's own, so that the checkpoint already in the folder stays whole until the
    # new manifest replaces it (its slabs are removed only then).
    save_id = sim.comm.bcast(secrets.token_hex(4) if sim.rank == ROOT else None, root=ROOT)
    name = f"rows_{bounds.first:07d}_{bounds.end:07d}_{save_id}.npz"

    def write_slab():
        with atomic_write(folder / name) as file:
            np.savez(file, step_count=np.array(sim.step_count), **arrays)

    agree(sim.comm, write_slab)
    totals = sim._sum(slab.emitter_totals()) if sim.emitters else np.zeros(0)
    retired = sim._sum([slab._retired["source"], slab._retired["sink"]])
    (removed_by_obstacles,) = sim._sum([slab._removed_by_obstacles])
    slabs = sim.comm.gather({"file": name, "first": bounds.first, "end": bounds.end}, root=ROOT)
    scene = sim.scene

    def write_manifest():
        manifest = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "reflow_version": __version__,
            "grid_size": list(sim.grid_size),
            "slabs": slabs,
            "params": dataclasses.asdict(sim.params),
            "emitters": [dataclasses.asdict(e) for e in sim.emitters],
            "ledger_totals": totals.tolist(),
            "retired": {"source": float(retired[0]), "sink": float(retired[1])},
            "removed_by_obstacles": float(removed_by_obstacles),
            "step_count": sim.step_count,
            "time": sim.time,
            "time_origin": [sim._clock.origin_time, sim._clock.origin_step],
            "scene": scene_record(scene),
        }
        with atomic_write(folder / MANIFEST, "w") as file:
            json.dump(manifest, file, indent=1)
        listed = {s["file"] for s in slabs}
        for old in folder.glob("rows_*.npz"):  # the slabs of earlier saves
            if old.name not in listed:
                old.unlink()

    agree(sim.comm, write_manifest if sim.rank == ROOT else lambda: None)


def read_manifest(path) -> dict:
    """The manifest of the checkpoint folder ``path``, checked."""
    if checked_path("checkpoint", path).is_file():
        if Path(path).suffix == ".npz":
            raise corrupt(path, "it is a file, a checkpoint of one GPU: resume it without mpiexec")
        raise corrupt(path, "it is a file; a checkpoint of several GPUs is a folder")
    file = Path(path) / MANIFEST
    try:
        manifest = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise corrupt(path, f"no {MANIFEST} in it (not a distributed checkpoint, or one whose save did not end)")
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise corrupt(path, f"its {MANIFEST} cannot be read ({error})") from None
    if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
        raise corrupt(path, "not a reflow distributed checkpoint")
    check_version(path, manifest, FORMAT_VERSION)
    problem = _manifest_problem(manifest)
    if problem:
        raise corrupt(path, f"its {MANIFEST} is corrupted ({problem})")
    return manifest


def _whole(value, low: int, high: float = math.inf) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _number(value, low: float = -math.inf) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= low


def _manifest_problem(manifest: dict) -> str | None:
    """What in a manifest no save wrote, or None; the values themselves are checked as a
    Simulation checks them when the state is put together."""
    missing = [key for key in MANIFEST_KEYS if key not in manifest]
    if missing:
        return f"fields missing: {', '.join(missing)}"
    sides = manifest["grid_size"]
    if not isinstance(sides, list) or len(sides) not in (2, 3) or not all(_whole(n, 1) for n in sides):
        return f"grid_size = {sides!r}, expected 2 or 3 whole numbers >= 1"
    rows = sides[-1]  # slabs are rows of the slowest axis (y in 2D, z in 3D)
    slabs = manifest["slabs"]
    if not isinstance(slabs, list) or not slabs or not all(_slab_entry(slab, rows) for slab in slabs):
        return f"slabs = {slabs!r}, expected a list of {{file: 'rows_*.npz', first, end}} rows within 0 and {rows}"
    bounds = sorted((slab["first"], slab["end"]) for slab in slabs)
    if [first for first, _ in bounds] != [0, *(end for _, end in bounds[:-1])] or bounds[-1][1] != rows:
        return f"slabs = {slabs!r}, expected rows that tile 0 to {rows}, each row once"
    emitters = manifest["emitters"]
    if not isinstance(manifest["params"], dict) or not isinstance(emitters, list):
        return "params and emitters must be a table and a list"
    try:
        kinds = [e.kind for e in restored_emitters(emitters, tuple(sides))]
        restored_retired(manifest["retired"])
    except (TypeError, ValueError) as error:
        return str(error)
    totals = manifest["ledger_totals"]
    if not isinstance(totals, list) or len(totals) != len(emitters) or not all(map(_number, totals)):
        return f"ledger_totals = {totals!r}, expected a number an emitter"
    if any(total < 0 if kind == "source" else total > 0 for kind, total in zip(kinds, totals)):
        return f"ledger_totals = {totals!r}: sources add mass (>= 0), sinks take it (<= 0)"
    if not _number(manifest["removed_by_obstacles"], 0.0) or not _number(manifest["time"], 0.0):
        return "removed_by_obstacles and time must be numbers >= 0"
    if not _whole(manifest["step_count"], 0, MAX_STEPS):
        return f"step_count = {manifest['step_count']!r}, expected a whole number >= 0"
    scene = manifest["scene"]
    if scene is not None and not (isinstance(scene, dict) and all(isinstance(scene.get(k), str) for k in SCENE_KEYS)):
        return "scene"
    return None


def _slab_entry(slab, rows: int) -> bool:
    return (
        isinstance(slab, dict)
        and isinstance(slab.get("file"), str)
        and re.fullmatch(r"rows_\d+_\d+(_[0-9a-f]+)?\.npz", slab["file"])  # (earlier saves had no id) is not None
        and _whole(slab.get("first"), 0, rows)
        and _whole(slab.get("end"), 0, rows)
        and slab["first"] < slab["end"]
    )


def _local_arrays(path, manifest: dict, sim: DistributedSimulation) -> dict[str, np.ndarray]:
    """This rank's rows, halo included, of every saved array, from the slabs that overlap them."""
    first, end = sim.bounds.local_first, sim.bounds.local_end
    found: dict[str, np.ndarray] = {}
    filled: dict[str, int] = {}  # rows of each array, so that one that some slabs lack is seen
    for slab in manifest["slabs"]:
        low, high = max(first, slab["first"]), min(end, slab["end"])
        if low >= high:
            continue
        try:
            saved = load_npz(Path(path) / slab["file"])
        except DAMAGED_FILE_ERRORS as error:
            raise corrupt(path, f"its slab {slab['file']} cannot be read ({type(error).__name__}: {error})") from None
        if not all(isinstance(value, np.ndarray) for value in saved.values()):
            raise corrupt(path, f"its slab {slab['file']} is damaged (a member is not a numpy array)")
        if int(saved.pop("step_count", -1)) != manifest["step_count"]:
            raise corrupt(path, f"its slab {slab['file']} is not of the manifest's step {manifest['step_count']}")
        for key, rows in saved.items():
            if rows.ndim == 0 or len(rows) != slab["end"] - slab["first"]:
                count = "no" if rows.ndim == 0 else len(rows)
                raise corrupt(
                    path,
                    f"its slab {slab['file']} holds {count} rows of {key}, not its rows {slab['first']} to {slab['end']}",
                )
            if key not in found:
                found[key] = np.zeros((end - first, *rows.shape[1:]), rows.dtype)
            elif found[key].shape[1:] != rows.shape[1:]:
                raise corrupt(path, f"its slabs' rows of {key} differ in shape")
            found[key][low - first : high - first] = rows[low - slab["first"] : high - slab["first"]]
            filled[key] = filled.get(key, 0) + high - low
    partial = [key for key, count in filled.items() if count != end - first]
    if partial:
        raise corrupt(path, f"its slabs differ: {', '.join(partial)} in some, not in the others")
    missing = [key for key in SLAB_ARRAYS if key not in found]
    if missing:
        raise corrupt(path, f"its slabs lack {', '.join(missing)}")
    slab = sim._slab
    if found["solid"].shape != slab.shape:
        raise corrupt(path, f"its slabs hold rows of shape {found['solid'].shape[1:]}, the grid's are {slab.shape[1:]}")
    try:
        check_state(found["solid"], found["motion"], found["matter"], slab.dimensions, slab.params, whole_grid=False)
        if "force_field" in found:
            array("force_field", found["force_field"], slab.shape + (slab.dimensions,), -MAX_MAGNITUDE, MAX_MAGNITUDE)
    except ValueError as error:
        raise corrupt(path, f"its slabs are inconsistent ({error})") from None
    return found


def load(path, *, comm=None, steps_per_exchange: int = 1) -> DistributedSimulation:
    """The simulation of the checkpoint folder ``path`` on the ranks of ``comm`` (collective)."""

    manifest = read_manifest(path)  # the same file for every rank: the same outcome
    dims = len(manifest["grid_size"])
    try:
        record = manifest["params"]
        params = restored_params(record | {"dim": dims} if isinstance(record, dict) else record)
        emitters = restored_emitters(manifest["emitters"], tuple(manifest["grid_size"]))
        clock = restored_clock(manifest["time"], manifest["step_count"], manifest.get("time_origin"), params.dt)
    except (TypeError, ValueError) as error:
        raise corrupt(path, f"its {MANIFEST} is corrupted ({error})") from None
    sim = DistributedSimulation(*manifest["grid_size"], params, comm=comm, steps_per_exchange=steps_per_exchange)
    arrays = agree(sim.comm, lambda: _local_arrays(path, manifest, sim))
    total = sim.comm.allreduce(float(arrays["matter"][sim.bounds.owned][..., 0].sum(dtype=np.float64)))
    try:  # the same total on every rank: the same outcome
        check_total_mass(total, math.prod(manifest["grid_size"]))
    except ValueError as error:
        raise corrupt(path, f"its slabs are inconsistent ({error})") from None
    slab = sim._slab
    slab.restore(arrays["motion"], arrays["matter"], arrays["solid"])
    if "force_field" in arrays:
        slab.set_force_field(arrays["force_field"])
    whole_obstacles = sim.obstacles
    if sim.rank == ROOT:
        sim._root_obstacles = whole_obstacles
    for emitter, cells in zip(emitters, sim._fluid_cells(emitters)):
        sim._emitters.append(emitter)
        slab.add_emitter(emitter, cells)
    if sim.rank == ROOT:  # the totals are the whole grid's: counted once
        slab.restore_records(manifest["ledger_totals"], manifest["retired"], manifest["removed_by_obstacles"])
    sim._steps, sim._clock = manifest["step_count"], clock
    sim.scene = restored_scene(path, manifest["scene"])
    return sim


class CheckpointFolders:
    """Checkpoints ``checkpoint_<step>`` (folders) in ``folder``, keeping the newest
    ``keep`` of the series, as :class:`reflow.io.checkpoint.CheckpointSeries` does."""

    def __init__(self, folder, keep: int = 3, *, since: int = 0):
        self.folder, self.keep = Path(folder), keep
        self.kept = [path for path in continued_checkpoints(self.folder, "checkpoint_*", since)[0] if path.is_dir()]
        self._later = later_checkpoints(self.folder, since)

    def save(self, sim: DistributedSimulation) -> None:
        path = self.folder / f"checkpoint_{sim.step_count:010d}"
        sim.save(path)
        self.kept = [kept for kept in self.kept if kept != path] + [path]
        old = [later for later in self._later if later != path]
        self._later = []
        while len(self.kept) > self.keep:
            old.append(self.kept.pop(0))

        def remove():  # the root's folders: the ranks' own lists may differ where they see other files
            for checkpoint in old if sim.rank == 0 else ():
                remove_checkpoint(checkpoint)

        agree(sim.comm, remove)  # once a save, on every rank; a failure on the root stops them all
