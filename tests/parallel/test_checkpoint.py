"""Checkpoints of a distributed simulation: written by 3 ranks, loaded onto 2, the run goes on
bit for bit as one grid's uninterrupted run."""

import json

from tests.parallel.conftest import require_mpi, run_worker
from tests.parallel.test_simulation import assert_same, one_grid

require_mpi()


def test_checkpoint_of_three_ranks_continues_exactly_on_two(tmp_path):
    folder = tmp_path / "checkpoint"
    run_worker(tmp_path, 3, "save", folder, 20)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["grid_size"] == [20, 30] and manifest["step_count"] == 20
    assert [(s["first"], s["end"]) for s in manifest["slabs"]] == [(0, 10), (10, 20), (20, 30)]
    assert sorted(p.name for p in folder.iterdir()) == ["manifest.json"] + [s["file"] for s in manifest["slabs"]]

    found = run_worker(tmp_path, 2, "resume", folder, 20)
    assert_same(found, one_grid("2d", 40))

    # saving again onto the same folder from 2 ranks leaves only the new slabs
    run_worker(tmp_path, 2, "save", folder, 20)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert sorted(p.name for p in folder.iterdir()) == ["manifest.json"] + [s["file"] for s in manifest["slabs"]]
    assert len(manifest["slabs"]) == 2


def _doctored(folder, change):
    """A copy of the checkpoint ``folder`` with ``change(manifest, slab)`` applied to its manifest
    and its one slab's arrays."""
    import shutil

    import numpy as np

    copy = folder.with_name(f"{folder.name}-{len(list(folder.parent.iterdir()))}")
    shutil.copytree(folder, copy)
    manifest = json.loads((copy / "manifest.json").read_text())
    (slab_file,) = copy.glob("rows_*.npz")
    with np.load(slab_file) as data:
        slab = {key: data[key] for key in data.files}
    change(manifest, slab)
    (copy / "manifest.json").write_text(json.dumps(manifest))
    np.savez(slab_file, **slab)
    return copy


def _set(table, key, value):
    table[key] = value


DOCTORED = [
    (lambda m, s: m.pop("grid_size"), "manifest.json is corrupted (fields missing: grid_size)"),
    (lambda m, s: _set(m, "slabs", "x"), "manifest.json is corrupted (slabs = 'x'"),
    (lambda m, s: m["slabs"][0].__setitem__("file", "../elsewhere.npz"), "slabs = "),
    (lambda m, s: m["params"].__setitem__("viscosity", -1), "viscosity = -1 is not allowed"),
    (
        lambda m, s: s["matter"].__setitem__((0, 0, 0), float("nan")),
        "its slabs are inconsistent (matter = 'not finite'",
    ),
    (lambda m, s: s["matter"].__setitem__((0, 0, 0), -1.0), "a negative mass"),
    (
        lambda m, s: s["matter"][..., 0].__setitem__(Ellipsis, 3e38),
        "its slabs are inconsistent (matter = 'a total mass",
    ),
    (lambda m, s: s["motion"].__setitem__((0, 0, 0), 3.0), "an offset outside its cell"),
    (lambda m, s: _set(s, "motion", s["motion"].astype("float64")), "motion = 'float64"),
    (lambda m, s: _set(s, "solid", s["solid"].astype("int32")), "solid = 'int32' is not allowed: expected a bool mask"),
    (lambda m, s: s.pop("motion"), "its slabs lack motion"),
    (lambda m, s: _set(s, "motion", s["motion"][:, :, :3]), "motion = 'float32 (12, 16, 3)'"),
    (lambda m, s: _set(s, "matter", s["matter"][:5]), "holds 5 rows of matter, not its rows 0 to 12"),
    (lambda m, s: m["slabs"].append(dict(m["slabs"][0])), "expected rows that tile 0 to 12, each row once"),
    (
        lambda m, s: m["retired"].__setitem__("source", -1.0),
        "retired.source = -1.0 is not allowed: must lie in [0, inf]",
    ),
    (lambda m, s: _set(m, "time", 99.0), "time = 99.0 is not allowed: expected 3.0, the time of step 3"),
    (lambda m, s: m["emitters"][0].pop("colour"), "emitters = [{'kind': 'source'"),
    (
        lambda m, s: m["emitters"][0].__setitem__("position", [1e6, 1e6]),
        "emitters[0].position = (1000000.0, 1000000.0)",
    ),
    (lambda m, s: m["ledger_totals"].__setitem__(0, -15.0), "sources add mass (>= 0), sinks take it (<= 0)"),
]


def test_a_damaged_checkpoint_folder_is_refused_naming_what_is_wrong(tmp_path):
    """Every rank checks the manifest and its slabs' arrays as a one-GPU checkpoint is checked,
    so a resume from a damaged folder stops with the reason, not a traceback or a NaN run."""
    import subprocess
    import sys

    from tests.parallel.conftest import environment

    folder = tmp_path / "checkpoint"
    save = f"from reflow.parallel import DistributedSimulation as D; d = D(16, 12); d.write(mass=__import__('numpy').full((12, 16), 0.5)); d.add_source((8.0, 6.0), 2.0); d.step(3); d.save({str(folder)!r})"
    subprocess.run([sys.executable, "-c", save], check=True, env=environment(), timeout=120)
    cases = [(_doctored(folder, change), message) for change, message in DOCTORED]
    probe = (
        "import sys\nfrom reflow.parallel import checkpoint\n"
        "for path in sys.argv[1:]:\n"
        "    try:\n        checkpoint.load(path)\n        print('loaded')\n"
        "    except ValueError as error:\n        print(error)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe, *(str(path) for path, _ in cases)],
        check=True,
        capture_output=True,
        text=True,
        env=environment(),
        timeout=120,
    )
    lines = done.stdout.splitlines()
    assert len(lines) == len(cases), done.stdout + done.stderr
    for (path, message), line in zip(cases, lines):
        assert line.startswith(f"checkpoint = {str(path)!r} is not allowed: ") and message in line, line


def test_a_folder_saved_before_slab_files_named_their_save_still_loads(tmp_path):
    import subprocess
    import sys

    from tests.parallel.conftest import environment

    folder = tmp_path / "checkpoint"
    save = f"from reflow.parallel import DistributedSimulation as D; d = D(16, 12); d.step(2); d.save({str(folder)!r})"
    subprocess.run([sys.executable, "-c", save], check=True, env=environment(), timeout=120)
    manifest = json.loads((folder / "manifest.json").read_text())
    (slab,) = manifest["slabs"]
    old_name = "rows_0000000_0000012.npz"
    (folder / slab["file"]).rename(folder / old_name)
    slab["file"] = old_name
    (folder / "manifest.json").write_text(json.dumps(manifest))
    load = f"from reflow.parallel import checkpoint; print(checkpoint.load({str(folder)!r}).step_count)"
    done = subprocess.run([sys.executable, "-c", load], check=True, capture_output=True, text=True, env=environment())
    assert done.stdout.strip() == "2"
