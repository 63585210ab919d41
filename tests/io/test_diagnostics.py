"""The diagnostics log: the mass ledger balances, drift is warned of once, the CSV reads back."""

import warnings

import numpy as np
import pytest

import reflow
from reflow.io import DiagnosticsLog, MassDriftWarning
from reflow.io.diagnostics import COLUMNS, COLUMNS_3D
from tests.conftest import random_state

TOLERANCE = 1e-5


def record_every(log, sim, steps, records):
    rows = [log.record(sim)]
    for _ in range(records - 1):
        sim.step(steps)
        rows.append(log.record(sim))
    return rows


def test_closed_box_balances(rng, tmp_path):
    sim = reflow.Simulation(48, 40, gravity=(0.0, -0.01))
    random_state(sim, rng, fill=0.5, solid_fraction=0.03)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MassDriftWarning)
        with DiagnosticsLog(tmp_path / "box.csv", tolerance=TOLERANCE) as log:
            rows = record_every(log, sim, 200, 6)
    assert log.drift_started_at is None and log.records == 6
    assert [row["step"] for row in rows] == [0, 200, 400, 600, 800, 1000]
    mass0 = rows[0]["mass"]
    assert all(abs(row["accounting_error"]) <= TOLERANCE * mass0 for row in rows)
    assert all(row["injected"] == 0 and row["removed"] == 0 for row in rows)


def test_sources_and_sinks_keep_the_identity(rng, tmp_path):
    sim = reflow.Simulation(64, 48)
    random_state(sim, rng, fill=0.3, solid_fraction=0.0)
    sim.add_source((12.0, 30.0), 3.0, velocity=(0.4, 0.0), density=1.0)
    sim.add_source((50.0, 30.0), size=(4.0, 6.0), velocity=(-0.3, 0.1), rate=2.5)
    sim.add_sink((32.0, 4.0), 4.0)
    sim.add_sink((60.0, 44.0), size=(6.0, 6.0), rate=0.5)
    sim.step(50)  # the baseline comes after some injection: the ledger counts from the first record
    with warnings.catch_warnings():
        warnings.simplefilter("error", MassDriftWarning)
        with DiagnosticsLog(tmp_path / "flow.csv", tolerance=TOLERANCE) as log:
            rows = record_every(log, sim, 100, 8)
    assert log.drift_started_at is None
    first, last = rows[0], rows[-1]
    assert first["injected"] > 0 and last["injected"] > first["injected"] and last["removed"] > first["removed"]
    for row in rows:
        expected = first["mass"] + (row["injected"] - first["injected"]) - (row["removed"] - first["removed"])
        assert row["accounting_error"] == pytest.approx(row["mass"] - expected, abs=1e-9)
        assert abs(row["accounting_error"]) <= TOLERANCE * max(row["mass"], first["mass"])


def test_mass_the_ledger_does_not_see_warns_once(rng, tmp_path):
    sim = reflow.Simulation(40, 32)
    random_state(sim, rng, fill=0.5, solid_fraction=0.0)
    sim.add_source((20.0, 20.0), 3.0, rate=0.5)
    with warnings.catch_warnings(record=True) as caught, DiagnosticsLog(tmp_path / "drift.csv") as log:
        warnings.simplefilter("always")  # so that "once" is the log's doing, not the filter's
        record_every(log, sim, 100, 3)  # steps 0, 100, 200 balance
        assert not caught
        sim.step(100)
        added = 0.01 * sim.total_mass()
        sim.write(mass=sim.read()["mass"] * 1.01)  # 1 % more mass, behind the ledger's back
        rows = record_every(log, sim, 100, 3)  # steps 300, 400, 500 do not
    assert [w.category for w in caught] == [MassDriftWarning]
    assert caught[0].filename == __file__  # it points at the caller of record()
    message = str(caught[0].message)
    assert "started at step 300" in message and "balanced at step 200" in message
    assert log.drift_started_at == 300
    for row in rows:
        assert row["accounting_error"] == pytest.approx(added, rel=1e-4)


def test_nan_mass_is_drift(tmp_path):
    class Stub:
        def __init__(self, mass):
            self.mass = mass

        def diagnostics(self):
            return dict.fromkeys(("step", "time", "kinetic_energy", "max_speed", "filled_fraction"), 0) | {
                "mass": self.mass,
                "injected": 0.0,
                "removed": 0.0,
                "momentum": (0.0, 0.0),
            }

    with DiagnosticsLog(tmp_path / "nan.csv") as log:
        log.record(Stub(1.0))
        with pytest.warns(MassDriftWarning, match="started at step 0"):
            log.record(Stub(float("nan")))
    assert log.drift_started_at == 0


def test_csv_round_trips(rng, tmp_path):
    sim = reflow.Simulation(32, 24)
    random_state(sim, rng, fill=0.4, solid_fraction=0.0)
    sim.add_source((8.0, 16.0), 2.0, velocity=(0.3, 0.0), rate=0.7)
    sim.add_sink((24.0, 4.0), 3.0)
    path = tmp_path / "run.csv"
    with DiagnosticsLog(path) as log:
        rows = record_every(log, sim, 25, 5)
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS)
    columns = DiagnosticsLog.read(path)
    assert list(columns) == list(COLUMNS)
    assert columns["step"].dtype == np.int64 and columns["mass"].dtype == np.float64
    for name in COLUMNS:
        np.testing.assert_array_equal(columns[name], [row[name] for row in rows])  # exactly: floats as repr
    assert columns["time"][-1] == 100 * sim.params.dt


def test_previous_file_is_kept_until_the_log_closes(rng, tmp_path):
    sim = reflow.Simulation(16, 16)
    random_state(sim, rng)
    path = tmp_path / "run.csv"
    path.write_text("previous\n")
    with DiagnosticsLog(path) as log:
        log.record(sim)
        assert path.read_text() == "previous\n"
    assert DiagnosticsLog.read(path)["step"].tolist() == [0]
    with DiagnosticsLog(path):
        pass  # nothing recorded: nothing replaced
    assert DiagnosticsLog.read(path)["step"].tolist() == [0]
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]  # no temporary file left behind


def test_a_crashed_run_keeps_what_it_recorded(rng, tmp_path):
    sim = reflow.Simulation(16, 16)
    random_state(sim, rng)
    path = tmp_path / "run.csv"
    with pytest.raises(RuntimeError), DiagnosticsLog(path) as log:
        record_every(log, sim, 10, 3)
        raise RuntimeError("the run failed")
    assert DiagnosticsLog.read(path)["step"].tolist() == [0, 10, 20]
    assert [p.name for p in tmp_path.iterdir()] == ["run.csv"]


@pytest.mark.parametrize("tolerance", [0, -1e-5, float("nan"), "1e-5", True])
def test_bad_tolerance(tmp_path, tolerance):
    with pytest.raises(ValueError, match="tolerance"):
        DiagnosticsLog(tmp_path / "run.csv", tolerance=tolerance)


def test_record_outside_the_block(tmp_path):
    with pytest.raises(RuntimeError, match="with DiagnosticsLog"):
        DiagnosticsLog(tmp_path / "run.csv").record(None)


HEADER = ",".join(COLUMNS)
ROW = "0,0.0,1.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.5"


@pytest.mark.parametrize(
    "text,message",
    [
        ("", "is empty"),
        (HEADER + "\n", "holds no records"),
        ("a,b\n1,2\n", "its header is 'a,b'"),
        (f"{HEADER}\n{ROW}\n0,1\n", "line 3: 2 fields, expected 11"),
        (f"{HEADER}\n{ROW.replace('1.0', 'heavy')}\n", "line 2, column mass: 'heavy' is not a number"),
        (f"{HEADER}\n{ROW.replace('0,', '0.5,', 1)}\n", "line 2, column step: '0.5' is not an integer"),
        (
            f"{HEADER}\n{ROW.replace('0,', '9' * 23 + ',', 1)}\n",
            "column step: '99999999999999999999999' is not an integer",
        ),
        ("x" * 200_000 + "\n", "field larger than field limit"),
    ],
    ids=[
        "empty",
        "header only",
        "wrong header",
        "short row",
        "not a number",
        "fractional step",
        "huge step",
        "huge field",
    ],
)
def test_read_names_the_file_and_the_problem(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match="bad.csv") as error:
        DiagnosticsLog.read(path)
    assert message in str(error.value)


def test_read_rejects_binary(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_bytes(bytes(range(128, 256)))
    with pytest.raises(ValueError, match="not UTF-8 text"):
        DiagnosticsLog.read(path)


def test_3d_logs_have_momentum_z(rng, tmp_path):
    sim = reflow.Simulation(12, 10, 8)
    random_state(sim, rng, fill=0.5, solid_fraction=0.0)
    sim.write(velocity=np.broadcast_to([0.0, 0.0, 0.3], sim.shape + (3,)))
    path = tmp_path / "run.csv"
    with DiagnosticsLog(path) as log:
        rows = record_every(log, sim, 5, 2)
    assert path.read_text().splitlines()[0] == ",".join(COLUMNS_3D)
    assert COLUMNS_3D.index("momentum_z") == COLUMNS.index("momentum_y") + 1
    columns = DiagnosticsLog.read(path)
    assert list(columns) == list(COLUMNS_3D)
    np.testing.assert_array_equal(columns["momentum_z"], [row["momentum_z"] for row in rows])
    assert columns["momentum_z"][0] == pytest.approx(0.3 * columns["mass"][0], rel=1e-5)  # every cell moves in z
    with DiagnosticsLog(tmp_path / "other.csv") as log:
        log.record(sim)
        with pytest.raises(ValueError, match="this log records a 3D simulation"):
            log.record(reflow.Simulation(4, 4))


def test_resuming_keeps_the_earlier_rows_and_refuses_a_damaged_log(tmp_path):
    path = tmp_path / "run.csv"
    sim = reflow.Simulation(16, 12)
    sim.add_source((8.0, 8.0), 2.0, velocity=(0.2, 0.0), rate=1.0)
    with DiagnosticsLog(path) as log:
        for _ in range(4):
            log.record(sim)
            sim.step(5)
    assert list(DiagnosticsLog.read(path)["step"]) == [0, 5, 10, 15]
    with DiagnosticsLog(path, resume_at=10) as log:  # a checkpoint at step 10, the run now at 20
        log.record(sim)
    kept = DiagnosticsLog.read(path)
    assert list(kept["step"]) == [0, 5, 20]
    assert abs(kept["accounting_error"][-1]) < 1e-5 * kept["mass"][-1]  # against the first row's baseline
    before = path.read_text()
    with pytest.raises(ValueError, match=r"3D simulation is not allowed: the log resumed at .*run.csv records a 2D"):
        DiagnosticsLog(path, resume_at=10, dimensions=3)  # before a run, not at its first record
    with (
        pytest.raises(ValueError, match=r"the log resumed at .*run.csv records a 2D simulation"),
        DiagnosticsLog(path, resume_at=10) as log,
    ):
        log.record(reflow.Simulation(4, 4, 4))
    assert path.read_text() == before
    with pytest.raises(TypeError, match="sim = 'x' is not allowed: expected a Simulation"), DiagnosticsLog(path) as log:
        log.record("x")
    path.write_text("not,a,log\n1,2,3\n")
    with pytest.raises(ValueError, match="run.csv"):
        DiagnosticsLog(path, resume_at=10)
    assert path.read_text() == "not,a,log\n1,2,3\n"


def test_a_log_resumes_at_a_step(tmp_path):
    with pytest.raises(ValueError, match="resume_at = -3 is not allowed"):
        DiagnosticsLog(tmp_path / "d.csv", resume_at=-3)
