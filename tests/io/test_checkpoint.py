"""Checkpoints: exact restart, atomic writes, refused files."""

import json
import pickle

import numpy as np
import pytest

import reflow
from reflow.io import checkpoint
from reflow.io.checkpoint import CheckpointSeries
from reflow.sim.state import SNAPSHOT_KEYS
from tests.conftest import random_state


def busy_simulation(rng, **params):
    sim = reflow.Simulation(40, 32, stencil_radius=2, diffusion_radius=0.3, **params)
    random_state(sim, rng, fill=0.4)
    sim.add_source((8.0, 20.0), 3.0, velocity=(0.5, 0.0), colour=(0, 1, 0), rate=2.0)
    sim.add_sink((35.0, 5.0), size=(6.0, 4.0))
    sim.set_force_field(rng.uniform(-0.01, 0.01, (32, 40, 2)))
    sim.set_brush((20.0, 16.0), 6.0, velocity=(0.0, 0.4), strength=0.1)
    return sim


@pytest.mark.parametrize("params", [{}, {"storage": "packed", "pipeline": "fused"}])
def test_resumed_run_is_bit_identical(rng, tmp_path, params):
    sim = busy_simulation(rng, **params)
    sim.step(37)
    sim.save(tmp_path / "mid.npz")
    sim.step(150)
    resumed = reflow.Simulation.load(tmp_path / "mid.npz")
    assert resumed.step_count == 37 and resumed.params == sim.params
    resumed.step(150)
    a, b = sim.read(), resumed.read()
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    assert resumed.injected_mass() == sim.injected_mass() and resumed.removed_mass() == sim.removed_mass()
    assert resumed.time == sim.time and np.array_equal(resumed.obstacles, sim.obstacles)


def test_interrupted_write_keeps_the_previous_checkpoint(rng, tmp_path, monkeypatch):
    sim = busy_simulation(rng)
    path = tmp_path / "run.npz"
    sim.save(path)
    before = path.read_bytes()
    sim.step(10)

    def savez_then_crash(file, **arrays):
        file.write(b"PK\x03\x04 half a zip")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez", savez_then_crash)
    with pytest.raises(OSError, match="No space left"):
        sim.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["run.npz"]
    assert reflow.Simulation.load(path).step_count == 0


def boasting(raw: bytes) -> bytes:
    """``raw`` with the motion array's header claiming terabytes, in the header's padding: the same length."""
    claim, boast = b"'shape': (32, 40, 4), }", b"'shape': (32, 40000000000, 4), }"
    start = raw.index(claim)
    return raw[:start] + boast + raw[start + len(boast) :]  # over the claim and the padding after it


@pytest.mark.parametrize(
    "damage,message",
    [
        (lambda raw: raw[: len(raw) // 2], "truncated or corrupted"),
        (lambda raw: raw[:100] + bytes(200) + raw[300:], "truncated or corrupted"),
        (lambda raw: b"not a checkpoint at all", "truncated or corrupted"),
        (
            boasting,
            r"truncated or corrupted \(motion.npy: truncated: its header says float32 of shape \(32, 40000000000, 4\)",
        ),
    ],
)
def test_damaged_checkpoints_are_refused(rng, tmp_path, damage, message):
    path = tmp_path / "c.npz"
    busy_simulation(rng).save(path)
    path.write_bytes(damage(path.read_bytes()))
    with pytest.raises(ValueError, match=f"checkpoint = .*c.npz.* is not allowed: {message}"):
        checkpoint.load(path)


def test_randomly_damaged_checkpoints_load_or_are_refused(rng, tmp_path):
    """Bytes overwritten, zeroed or cut anywhere in the file: the load succeeds (the damage fell in
    values that are still valid) or raises the checkpoint's ValueError, never anything else."""
    path = tmp_path / "c.npz"
    busy_simulation(rng).save(path)
    raw = path.read_bytes()
    damaged = tmp_path / "damaged.npz"
    refused = 0
    for case in range(300):
        data = bytearray(raw)
        start, length = int(rng.integers(len(data))), int(rng.integers(1, 64))
        if case % 3 == 0:
            data[start : start + length] = rng.integers(0, 256, length, dtype=np.uint8).tobytes()
        elif case % 3 == 1:
            data[start : start + length] = bytes(length)
        else:
            del data[start:]
        damaged.write_bytes(bytes(data))
        try:
            checkpoint.load(damaged).release()
        except ValueError as error:
            assert str(error).startswith("checkpoint = "), error
            refused += 1
    assert refused > 100  # the damage does break files


def test_a_checkpoint_path_must_be_a_path(tmp_path):
    sim = reflow.Simulation(4, 4)
    sim.save(tmp_path / "kept.npz")
    with open(tmp_path / "kept.npz", "rb") as file:
        for call in (lambda: checkpoint.load(file.fileno()), lambda: sim.save(file.fileno())):
            with pytest.raises(TypeError, match=r"checkpoint = \d+ is not allowed: expected a path"):
                call()
        assert file.read(4) == b"PK\x03\x04"  # its descriptor was not taken for a path, and closed


def test_pickled_files_are_refused(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(path, meta=np.array([{"format": "reflow-checkpoint"}], dtype=object), motion=np.zeros(1))
    with pytest.raises(ValueError, match="pickled objects"):
        checkpoint.load(path)
    raw = tmp_path / "evil.pkl"
    raw.write_bytes(pickle.dumps({"motion": 1}))
    with pytest.raises(ValueError, match="a pickle, which reflow never loads"):
        checkpoint.load(raw)


def test_wrong_version_and_foreign_files_are_refused(rng, tmp_path):
    path = tmp_path / "c.npz"
    busy_simulation(rng).save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["format_version"] = 99
    np.savez(path, **{**arrays, "meta": np.array(json.dumps(meta))})
    with pytest.raises(ValueError, match="format version 99"):
        checkpoint.load(path)
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a reflow checkpoint"):
        checkpoint.load(tmp_path / "other.npz")


def _set(container, key, value):
    container[key] = value


@pytest.mark.parametrize(
    "doctor,message",
    [
        (
            lambda meta, arrays: _set(arrays, "ledger", np.zeros(arrays["ledger"].size + 1)),
            "ledger = .* expected \\d+ finite float64 sums",
        ),
        (lambda meta, arrays: arrays["matter"].__setitem__((0, 0, 0), np.nan), "matter = 'not finite'"),
        (lambda meta, arrays: arrays["matter"].__setitem__((0, 0, 0), -1.0), "negative mass"),
        (lambda meta, arrays: arrays["motion"].__setitem__((0, 0, 0), 0.9), "offset outside its cell"),
        (lambda meta, arrays: arrays["motion"].__setitem__((0, 0, 2), 1e30), "velocity beyond any step's reach"),
        (lambda meta, arrays: arrays["matter"].__setitem__((0, 0, 2), 7.0), "a colour outside \\[0, 1\\]"),
        (
            lambda meta, arrays: arrays["matter"][..., 0].__setitem__(
                Ellipsis, 3e38
            ),  # no step reaches it from write()'s
            "a total mass of 1.152e\\+41' is not allowed: at most twice 1.26765e\\+30 \\(MAX_MASS",
        ),
        (lambda meta, arrays: arrays["ledger"].__setitem__(0, -1.0), "a source that injected a negative mass"),
        (lambda meta, arrays: _set(arrays, "motion", arrays["motion"].astype(str)), "motion = .* expected float32"),
        (lambda meta, arrays: _set(arrays, "solid", np.ones_like(arrays["solid"])), "mass inside an obstacle"),
        (lambda meta, arrays: meta["emitters"][0].__setitem__("kind", "vortex"), "kind = 'vortex'"),
        (
            lambda meta, arrays: meta["emitters"][0].__setitem__("position", [1e6, 1e6]),
            r"emitters\[0\].position = \(1000000.0, 1000000.0\) is not allowed: the source covers no cell",
        ),
        (lambda meta, arrays: _set(meta, "step_count", 1.5), "step_count = 1.5"),
        (lambda meta, arrays: _set(meta, "time", 99.0), "time = 99.0 is not allowed: expected 3.0, the time of step 3"),
        (lambda meta, arrays: _set(meta, "time_origin", [0.0]), "time_origin = \\[0.0\\] is not allowed: expected"),
        (lambda meta, arrays: meta.pop("step_count"), "fields missing: step_count"),
        (lambda meta, arrays: _set(meta, "retired", [1]), "retired = \\[1\\]"),
        (lambda meta, arrays: _set(meta, "scene", 3), "metadata is corrupted \\(scene\\)"),
        (lambda meta, arrays: meta["params"].__setitem__("bogus", 3), "params = \\['bogus'\\]"),
        (lambda meta, arrays: _set(meta, "brush", {"position": [1, 2]}), "brush = .* expected None or a table"),
        (
            lambda meta, arrays: _set(
                meta, "brush", {"position": [1, 2], "radius": -1, "velocity": [0, 0], "strength": 0.1}
            ),
            "radius = -1 is not allowed",
        ),
    ],
)
def test_checkpoints_with_inconsistent_contents_are_refused(rng, tmp_path, doctor, message):
    """A file that is a valid archive but whose contents no simulation wrote is refused, naming
    the field, before anything reaches the GPU."""
    path = tmp_path / "c.npz"
    sim = reflow.Simulation(24, 16)
    random_state(sim, rng, fill=0.5)
    sim.add_source((6.0, 8.0), 2.0, velocity=(0.3, 0.0))
    sim.step(3)
    sim.save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    doctor(meta, arrays)
    np.savez(path, **{**arrays, "meta": np.array(json.dumps(meta))})
    with pytest.raises(ValueError, match=f"checkpoint = .*c.npz.* is not allowed: .*{message}"):
        checkpoint.load(path)


def test_time_does_not_depend_on_how_the_steps_were_split(tmp_path):
    """10 steps, or 7, a checkpoint and 3, end at the same time, also across a change of dt: a
    resumed run's frames and logs carry the times of the run that never stopped."""
    whole = reflow.Simulation(16, 16, dt=0.37)
    whole.step(10)
    whole.set_params(dt=0.31)
    whole.step(10)
    split = reflow.Simulation(16, 16, dt=0.37)
    split.step(7)
    split.save(tmp_path / "a.npz")
    split = reflow.Simulation.load(tmp_path / "a.npz")
    split.step(3)
    split.set_params(dt=0.31)
    for _ in range(5):
        split.step(1)
        split.timed_step()
    split.save(tmp_path / "b.npz")
    assert reflow.Simulation.load(tmp_path / "b.npz").time == split.time == whole.time == 10 * 0.37 + 10 * 0.31


def test_setting_the_step_count_or_the_time_keeps_the_other_and_saves(tmp_path):
    sim = reflow.Simulation(16, 16, dt=0.37)
    sim.step(10)
    sim.set_params(viscosity=0.05)
    sim.step(5)
    time = sim.time
    sim.step_count = 0  # a count restarted: the time goes on from where it was
    assert sim.time == time
    sim.step(2)
    sim.time = 1.5
    assert sim.step_count == 2 and sim.time == 1.5
    sim.step(1)
    sim.save(tmp_path / "s.npz")
    loaded = reflow.Simulation.load(tmp_path / "s.npz")
    assert (loaded.step_count, loaded.time) == (3, 1.5 + 0.37)
    snapshot = loaded.snapshot()
    del snapshot["time_origin"]  # as snapshots made before it was kept
    assert reflow.Simulation.from_snapshot(snapshot).time == 1.5 + 0.37
    for name, value, message in (
        ("step_count", -1, "step_count = -1 is not allowed"),
        ("step_count", 1.5, "step_count = 1.5 is not allowed"),
        ("time", -1.0, "time = -1.0 is not allowed"),
        ("time", float("nan"), "time = nan is not allowed"),
    ):
        with pytest.raises(ValueError, match=message):
            setattr(loaded, name, value)
    loaded.step_count = np.int64(4)  # a numpy integer is taken, as a Python one, and saves
    loaded.save(tmp_path / "s.npz")
    future = loaded.snapshot() | {"time_origin": [0.0, 9]}  # an origin after its step
    with pytest.raises(ValueError, match=r"time_origin\[1\] = 9 is not allowed"):
        reflow.Simulation.from_snapshot(future)


def test_a_checkpoint_without_its_time_origin_loads(tmp_path):
    """Files saved before the time origin was kept continue from their time."""
    sim = reflow.Simulation(16, 16, dt=0.37)
    sim.step(7)
    sim.save(tmp_path / "c.npz")
    with np.load(tmp_path / "c.npz") as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    del meta["time_origin"]
    np.savez(tmp_path / "c.npz", **{**arrays, "meta": np.array(json.dumps(meta))})
    resumed = reflow.Simulation.load(tmp_path / "c.npz")
    resumed.step(3)
    assert resumed.time == 7 * 0.37 + 3 * 0.37


def test_a_checkpoint_folder_of_several_gpus_is_named_as_such(tmp_path):
    (tmp_path / "run").mkdir()
    with pytest.raises(ValueError, match="it is a folder, expected an .npz file"):
        reflow.Simulation.load(tmp_path / "run")
    (tmp_path / "run" / "manifest.json").write_text("{}")
    with pytest.raises(ValueError, match="run on several GPUs, which reflow.parallel.DistributedSimulation.load"):
        reflow.Simulation.load(tmp_path / "run")


def test_periodic_checkpoints_keep_the_newest(rng, tmp_path):
    sim = reflow.Simulation(16, 16)
    series = CheckpointSeries(tmp_path / "ckpt", keep=2)
    for _ in range(5):
        sim.step(10)
        series.save(sim)
    assert sorted(p.name for p in (tmp_path / "ckpt").iterdir()) == [
        "checkpoint_0000000040.npz",
        "checkpoint_0000000050.npz",
    ]


def test_a_second_run_keeps_its_own_checkpoints_and_replaces_another_runs_later_ones(tmp_path):
    """Rotation goes by the series, not by the step numbers in the folder: a shorter run after a
    longer one had deleted each checkpoint it wrote as older than the first run's. The earlier
    run's later checkpoints go when the new run has saved its first: left, they were the newest in
    the folder, and resuming from the newest resumed the other run."""
    folder = tmp_path / "ckpt"

    def run(steps, sim=None):
        sim = sim or reflow.Simulation(16, 16)
        series = CheckpointSeries(folder, keep=3, since=sim.step_count)
        while sim.step_count < steps:
            sim.step(2)
            series.save(sim)
        return sim

    def steps_in_folder():
        return sorted(int(p.stem.split("_")[1]) for p in folder.iterdir())

    run(12)
    assert steps_in_folder() == [8, 10, 12]
    CheckpointSeries(folder, keep=3)
    assert steps_in_folder() == [8, 10, 12]  # nothing goes before a new run has saved
    run(6)
    assert steps_in_folder() == [2, 4, 6]  # its own three
    resumed = reflow.Simulation.load(folder / "checkpoint_0000000002.npz")
    run(4, resumed)  # continues the series of steps <= 2, rewrites 4, and 6, its abandoned future, goes
    assert steps_in_folder() == [2, 4]
    run(12, reflow.Simulation.load(folder / "checkpoint_0000000002.npz"))
    assert steps_in_folder() == [8, 10, 12]
    # a run on several GPUs left its later checkpoints (folders with a manifest) there too
    for step in (14, 16):
        (folder / f"checkpoint_{step:010d}").mkdir()
        (folder / f"checkpoint_{step:010d}" / "manifest.json").write_text("{}")
    (folder / "checkpoint_0000000018").mkdir()  # one whose save was interrupted before its manifest
    (folder / "checkpoint_0000000019.notes").mkdir()  # not reflow's: kept
    run(14, reflow.Simulation.load(folder / "checkpoint_0000000012.npz"))
    assert steps_in_folder() == [10, 12, 14, 19] and (folder / "checkpoint_0000000014.npz").is_file()


def busy_simulation_3d(rng, **params):
    sim = reflow.Simulation(14, 12, 10, **params)
    random_state(sim, rng, fill=0.4)
    sim.add_source((4.0, 7.0, 5.0), 2.0, velocity=(0.5, 0.0, 0.1), colour=(0, 1, 0), rate=1.0)
    sim.add_sink((12.0, 2.0, 5.0), size=(3.0, 3.0, 4.0))
    sim.set_force_field(rng.uniform(-0.01, 0.01, (10, 12, 14, 3)))
    return sim


@pytest.mark.parametrize("params", [{}, {"storage": "packed"}])
def test_resumed_3d_run_is_bit_identical(rng, tmp_path, params):
    sim = busy_simulation_3d(rng, **params)
    sim.step(7)
    sim.save(tmp_path / "mid.npz")
    sim.step(20)
    meta, _ = checkpoint.read(tmp_path / "mid.npz")
    assert checkpoint.grid_size(meta) == (14, 12, 10)
    resumed = reflow.Simulation.load(tmp_path / "mid.npz")
    assert resumed.shape == (10, 12, 14) and resumed.step_count == 7 and resumed.params == sim.params
    resumed.step(20)
    a, b = sim.read(), resumed.read()
    for name in a:
        assert np.array_equal(a[name], b[name]), name
    assert resumed.injected_mass() == sim.injected_mass() and resumed.removed_mass() == sim.removed_mass()
    assert np.array_equal(resumed.obstacles, sim.obstacles)
    assert np.array_equal(resumed.force_field, sim.force_field)


def test_inconsistent_3d_checkpoints_name_the_grid(rng, tmp_path):
    path = tmp_path / "c.npz"
    busy_simulation_3d(rng).save(path)
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    np.savez(path, **{**arrays, "motion": arrays["motion"][..., :4]})  # a 2D layout in a 3D file
    with pytest.raises(
        ValueError,
        match=r"motion has shape \(10, 12, 14, 4\), expected \(10, 12, 14, 6\) for its 14 x 12 x 10 \(3D\) grid",
    ):
        checkpoint.load(path)
    meta = json.loads(str(arrays["meta"]))
    meta["depth"] = "ten"
    np.savez(path, **{**arrays, "meta": np.array(json.dumps(meta))})
    with pytest.raises(ValueError, match=r"its metadata is corrupted \(grid \(14, 12, 'ten'\)\)"):
        checkpoint.load(path)


def test_snapshots_hold_what_a_restart_needs_and_others_are_refused(rng):
    sim = busy_simulation(rng)
    snapshot = sim.snapshot()
    assert set(snapshot) == SNAPSHOT_KEYS
    source, sink = snapshot["emitters"]
    for bad, message in (
        ({"a": 1}, "snapshot = a dict without brush, emitters, force_field, "),
        ([1, 2], r"snapshot = \[1, 2\] is not allowed: expected the dict of Simulation.snapshot"),
        (snapshot | {"solid": np.zeros(5, bool)}, "solid = 'shape \\(5,\\)'"),
        (snapshot | {"emitters": [{"kind": "source"}]}, "each with colour, density, kind, position"),
        (snapshot | {"params": {k: v for k, v in snapshot["params"].items() if k != "dt"}}, "params = 'without dt'"),
        (snapshot | {"emitters": [source | {"rate": None}, sink]}, "rate and density are missing: a source takes"),
        (snapshot | {"emitters": [source | {"density": 1.0}, sink]}, "rate = 2.0 is not allowed: give either rate"),
        (snapshot | {"emitters": [source, sink | {"density": 1.0}]}, "density = 1.0 is not allowed: a sink has none"),
        (snapshot | {"force_field": np.zeros((3, 3, 2))}, "force_field = .* expected shape \\(32, 40, 2\\)"),
    ):
        with pytest.raises(ValueError, match=message):
            reflow.Simulation.from_snapshot(bad)
    restored = reflow.Simulation.from_snapshot(snapshot)
    sim.step(5)
    restored.step(5)
    assert all((restored.read()[key] == sim.read()[key]).all() for key in ("mass", "velocity", "position", "colour"))


def test_a_checkpoint_after_a_sink_is_removed_loads_and_resumes_exactly(rng, tmp_path):
    """A removed sink's ledger is kept as the mass it took (>= 0): its negative sum had been saved, and
    the checkpoint refused as inconsistent."""
    sim = reflow.Simulation(24, 16)
    random_state(sim, rng, fill=0.6)
    source = sim.add_source((4.0, 8.0), 2.0, rate=1.0)
    sink = sim.add_sink((20.0, 4.0), size=(4.0, 4.0))
    sim.step(30)
    sim.remove_emitter(sink)
    sim.remove_emitter(source)
    injected, removed = sim.injected_mass(), sim.removed_mass()
    assert removed > 0
    checkpoint.save(sim, tmp_path / "c.npz")
    resumed = reflow.Simulation.load(tmp_path / "c.npz")
    assert (resumed.injected_mass(), resumed.removed_mass()) == (injected, removed)
    sim.step(10)
    resumed.step(10)
    for name, values in sim.read().items():
        np.testing.assert_array_equal(resumed.read()[name], values, err_msg=name)
