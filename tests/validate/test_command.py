"""``reflow validate``: runs cases, writes plots, exits 1 on a miss and 2 on a bad case name."""

import subprocess
import sys

from reflow import validate
from reflow.cli import main
from reflow.validate.common import Figure, Result


def test_validate_writes_the_plot_and_a_line(tmp_path, capsys):
    assert main(["validate", "budget", "--size", "small", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("budget [small,") and "ledger error" in out and "pass" in out
    assert (tmp_path / "budget.png").read_bytes()[:4] == b"\x89PNG"


def test_a_missed_tolerance_exits_non_zero(tmp_path, capsys, monkeypatch):
    class Failing:
        NAME = "failing"

        @staticmethod
        def run(size):
            return Result("failing", size, [Figure("error", 2.0, 1.0)], "no device")

    monkeypatch.setitem(validate.CASES, "failing", Failing)
    assert main(["validate", "failing", "--size", "small", "--out", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "MISS" in out and "missed a tolerance: failing" in out
    assert (tmp_path / "failing.png").exists()


def test_an_unknown_case_is_refused(tmp_path, capsys):
    assert main(["validate", "budget", "dambreak", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "case = 'dambreak' is not allowed" in err and "dam-break" in err
    assert not tmp_path.exists() or not any(tmp_path.iterdir())  # nothing ran


def test_a_file_as_the_plots_folder_is_refused_before_anything_runs(tmp_path, capsys):
    taken = tmp_path / "plots"
    taken.write_text("kept")
    assert main(["validate", "budget", "--out", str(taken)]) == 2
    assert "is not allowed: it is a file; give a folder for the plots" in capsys.readouterr().err
    assert taken.read_text() == "kept"
    (tmp_path / "out/budget.png").mkdir(parents=True)  # where a plot goes
    assert main(["validate", "hydrostatic", "budget", "--out", str(tmp_path / "out")]) == 2
    assert "its budget.png, where the budget plot goes, is a folder" in capsys.readouterr().err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["budget.png"]  # the hydrostatic case did not run


def test_validate_has_help():
    result = subprocess.run(
        [sys.executable, "-m", "reflow", "validate", "--help"], check=False, capture_output=True, text=True
    )
    assert result.returncode == 0 and "usage: reflow validate" in result.stdout and "dam-break" in result.stdout
