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
