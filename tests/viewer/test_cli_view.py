"""reflow view on the command line: its help, and its message where there is no display."""

import os
import subprocess
import sys

import pytest


def reflow(*argv, env=None):
    return subprocess.run(
        [sys.executable, "-m", "reflow", *argv], check=False, capture_output=True, text=True, env=env, timeout=120
    )


def test_view_has_help():
    result = reflow("view", "--help")
    assert result.returncode == 0 and "usage: reflow view" in result.stdout
    for option in ("--grid", "--record", "--obstacles", "--steps-per-frame", "--vsync"):
        assert option in result.stdout


@pytest.mark.parametrize("display", [":12345", None], ids=["display-nowhere", "no-display"])
def test_without_a_display_view_points_to_the_headless_commands(display, viewer_installed):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    if display is not None:
        env["DISPLAY"] = display
    result = reflow("view", "dam-break", env=env)
    assert result.returncode == 2
    assert "reflow view: error:" in result.stderr and "display" in result.stderr
    assert "reflow run" in result.stderr and "reflow demo" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_headless_commands_need_none_of_the_viewers_dependencies(tmp_path):
    blocked = "import sys\nfor name in ('glfw', 'imgui_bundle', 'OpenGL'):\n    sys.modules[name] = None\n"
    code = blocked + (
        "from reflow.cli import main\n"
        "assert main(['scenes']) == 0\n"
        "assert main(['run', 'dam-break', '--size', '32x16', '--steps', '2', '--quiet']) == 0\n"
        "sys.exit(main(['view', 'dam-break']))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], check=False, capture_output=True, text=True, timeout=120, cwd=tmp_path
    )
    assert result.returncode == 2, result.stderr
    assert "pip install 'reflow[viewer]'" in result.stderr


def test_a_recording_over_the_shown_picture_or_nowhere_is_refused_before_a_window(tmp_path):
    import numpy as np
    from PIL import Image

    picture = tmp_path / "picture.gif"
    Image.fromarray(np.full((12, 16, 3), 200, np.uint8)).save(picture)
    before = picture.read_bytes()
    for record, message in [
        (str(picture), "output.video.file = "),
        ("", "record = '' is not allowed"),
    ]:
        result = reflow("view", str(picture), "--record", record)
        assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr
    assert picture.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["picture.gif"]
