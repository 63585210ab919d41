"""``reflow plot``: a diagnostics log becomes a PNG; a bad log is a clean error."""

import numpy as np
import pytest
from PIL import Image

import reflow
from reflow.cli import main
from reflow.cli.plot import DPI, FIGURE_INCHES
from reflow.io import DiagnosticsLog

PNG_SIZE = (round(FIGURE_INCHES[0] * DPI), round(FIGURE_INCHES[1] * DPI))  # (width, height) in pixels


@pytest.fixture(scope="module")
def log_path(tmp_path_factory):
    sim = reflow.Simulation(32, 24)
    sim.add_source((8.0, 16.0), 2.0, velocity=(0.3, 0.0), rate=0.7)
    sim.add_sink((24.0, 4.0), 3.0)
    path = tmp_path_factory.mktemp("log") / "run.csv"
    with DiagnosticsLog(path) as log:
        for _ in range(8):
            log.record(sim)
            sim.step(25)
    return path


def read_png(path):
    with Image.open(path) as image:
        assert image.format == "PNG"
        return np.asarray(image.convert("RGB"))


def test_plot_writes_a_png_beside_the_csv(log_path, capsys):
    assert main(["plot", str(log_path)]) == 0
    out = log_path.with_suffix(".png")
    pixels = read_png(out)
    assert pixels.shape[1::-1] == PNG_SIZE
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 10  # lines and text, not a blank page
    assert f"wrote {out}: 8 records" in capsys.readouterr().out


def test_plot_out_and_a_single_record(tmp_path):
    sim = reflow.Simulation(16, 16)
    with DiagnosticsLog(tmp_path / "one.csv") as log:
        log.record(sim)
    out = tmp_path / "figures" / "one.png"
    assert main(["plot", str(tmp_path / "one.csv"), "-o", str(out)]) == 0
    assert read_png(out).shape[1::-1] == PNG_SIZE


@pytest.mark.parametrize(
    "text,message",
    [("", "is empty"), ("time,mass\n0,1\n", "is not a diagnostics log"), (None, "No such file")],
    ids=["empty", "not a log", "missing"],
)
def test_plot_fails_cleanly_on_a_bad_csv(tmp_path, capsys, text, message):
    path = tmp_path / "bad.csv"
    if text is not None:
        path.write_text(text)
    assert main(["plot", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("reflow plot: error:") and "bad.csv" in err and message in err
    assert "Traceback" not in err
    assert not path.with_suffix(".png").exists()


def test_plot_rejects_other_formats(log_path, capsys, tmp_path):
    assert main(["plot", str(log_path), "-o", str(tmp_path / "run.jpg")]) == 2
    assert "expected a .png file" in capsys.readouterr().err
    assert main(["plot", str(log_path), "-o", ""]) == 2
    assert "out = '' is not allowed: expected a .png file" in capsys.readouterr().err


def test_failed_write_keeps_the_previous_png(log_path, tmp_path, monkeypatch, capsys):
    from matplotlib.figure import Figure

    out = tmp_path / "run.png"
    out.write_bytes(b"previous")

    def broken_savefig(self, file, **kwargs):
        file.write(b"half a PNG")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    assert main(["plot", str(log_path), "-o", str(out)]) == 1  # a file that cannot be written
    assert "No space left on device" in capsys.readouterr().err
    assert out.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["run.png"]  # no temporary file left behind
