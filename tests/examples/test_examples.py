"""Every example runs: headless to a video, in the viewer's absence with a clear message, and the
reference check within its tolerance."""

import os
import pkgutil
import re
import subprocess
import sys

import imageio.v3 as iio
import pytest

import reflow.examples
from reflow.examples import against_reference, droplet_3d, main, two_sources, whirlpool

VIDEO_EXAMPLES = [two_sources, whirlpool, droplet_3d]


@pytest.mark.parametrize("example", VIDEO_EXAMPLES, ids=lambda m: m.__name__.rsplit(".", 1)[-1])
def test_example_runs_headless_and_keeps_its_mass_ledger(example, tmp_path, capsys):
    out = tmp_path / "example.gif"
    assert main(example.make, "example", argv=["--headless", "--frames", "3", "--out", str(out)]) == 0
    assert iio.imread(out, index=None).shape[0] == 3
    printed = capsys.readouterr().out
    relative = float(re.search(r"accounting error \S+ \((\S+) of the mass\)", printed).group(1))
    assert relative < 1e-5, printed


def test_example_refuses_a_bad_output_before_it_runs(tmp_path, capsys):
    assert main(two_sources.make, "two_sources", argv=["--headless", "--out", str(tmp_path / "x.avi")]) == 2
    assert "out = " in capsys.readouterr().err and not any(tmp_path.iterdir())


@pytest.mark.parametrize(
    "program,said",
    [
        (["-m", "reflow.examples.two_sources", "--headless", "--frames", "1"], "two_sources: error: REFLOW_DEVICE"),
        (["-m", "reflow", "demo", "--size", "32x24", "--frames", "1"], "reflow demo: error: REFLOW_DEVICE"),
    ],
)
def test_without_an_opengl_context_an_example_or_a_command_says_why_in_one_line(tmp_path, program, said):
    """A bad REFLOW_DEVICE (a process's first context reads it) is said as such, not blamed on an option."""
    env = {**os.environ, "REFLOW_DEVICE": "gpu0"}
    done = subprocess.run(
        [sys.executable, *program, "--out", str(tmp_path / "x.gif")],
        check=False,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert done.returncode == 2 and done.stderr.startswith(said) and done.stderr.count("\n") == 1, done.stderr


def test_example_refuses_a_file_in_the_way_of_its_frames_folder(tmp_path, capsys):
    (tmp_path / "frames").write_text("kept")
    argv = ["--headless", "--frames", "1", "--out", f"{tmp_path / 'frames'}/"]
    assert main(two_sources.make, "two_sources", argv=argv) == 2
    assert "a file is in the way" in capsys.readouterr().err and (tmp_path / "frames").read_text() == "kept"


def test_example_without_a_display_says_how_to_run_it(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(two_sources.make, "two_sources", argv=[]) == 2
    assert "Or run it with --headless" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--steps", "0"], ["--seed", "-1"]])
def test_the_reference_example_refuses_bad_arguments(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        against_reference.main(argv)
    assert exit_.value.code == 2 and "is not allowed" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["--steps", "2"], ["--stencil-radius", "2"]])
def test_the_gpu_agrees_with_the_reference(argv, capsys):
    assert against_reference.main(argv) == 0
    assert "within 1e-05: yes" in capsys.readouterr().out


def test_every_example_is_listed_and_tested():
    listing = subprocess.run(
        [sys.executable, "-m", "reflow.examples"], capture_output=True, text=True, check=True
    ).stdout
    names = [m.name for m in pkgutil.iter_modules(reflow.examples.__path__) if not m.name.startswith("_")]
    assert set(names) == {m.__name__.rsplit(".", 1)[-1] for m in [*VIDEO_EXAMPLES, against_reference]}  # all tested
    assert all(f"- {name}: " in listing for name in names)
