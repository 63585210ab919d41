"""The viewer's tests open real windows: on the display there is, or under an Xvfb started here.

Without a display and without Xvfb they are skipped, except where the environment variable
CI is set: there they fail, so that CI can never pass by skipping them.
"""

import importlib
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

XVFB_SCREEN = "1280x800x24"
VIEWER_MODULES = ("glfw", "imgui_bundle", "OpenGL")


def unavailable(message: str):
    if os.environ.get("CI"):
        pytest.fail(f"{message}; CI must run the viewer's tests")
    pytest.skip(message)


def _start_xvfb(xvfb: str) -> tuple[subprocess.Popen, str]:
    """Xvfb on the first free display number, once its socket is up."""
    for number in range(99, 140):
        if Path(f"/tmp/.X{number}-lock").exists() or Path(f"/tmp/.X11-unix/X{number}").exists():
            continue
        # setpriv (util-linux) has Linux end Xvfb when the test process dies, even by a crash
        setpriv = shutil.which("setpriv")
        # -noreset: the server regenerates when its last client leaves, and refuses connections meanwhile
        command = [xvfb, f":{number}", "-screen", "0", XVFB_SCREEN, "-nolisten", "tcp", "-noreset"]
        process = subprocess.Popen(
            [setpriv, "--pdeathsig", "TERM", *command] if setpriv else command,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        deadline = time.monotonic() + 15.0
        while time.monotonic() < deadline and process.poll() is None:
            if Path(f"/tmp/.X11-unix/X{number}").exists():
                return process, f":{number}"
            time.sleep(0.05)
        process.kill()
        process.wait()
    raise RuntimeError("Xvfb did not start on any display from :99 to :139")


@pytest.fixture(scope="session")
def viewer_installed():
    """The viewer's dependencies (the extra ``viewer``): without them ``reflow view`` says to install them."""
    for module in VIEWER_MODULES:
        try:
            importlib.import_module(module)
        except ImportError:
            unavailable(f"the viewer's dependency {module} is not installed (pip install -e '.[test]')")


@pytest.fixture(scope="session")
def display(viewer_installed):
    """A display for the viewer's windows: $DISPLAY if set, otherwise an Xvfb for the session."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    xvfb = shutil.which("Xvfb")
    if xvfb is None:
        unavailable("no display (DISPLAY is unset) and no Xvfb (apt-get install xvfb)")
    process, name = _start_xvfb(xvfb)
    os.environ["DISPLAY"] = name
    try:
        yield name
    finally:
        del os.environ["DISPLAY"]
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


STILL_SCENE = """# A block of still fluid in a closed box without gravity.
[grid]
width = 96
height = 64

[params]
gravity = [0.0, 0.0]

[[fluid]]
position = [48.0, 32.0]
size = [40.0, 28.0]
colour = [0.2, 0.5, 1.0]
"""


@pytest.fixture
def still_scene(tmp_path):
    """A 96 x 64 scene of still fluid, no gravity, no sources."""
    path = tmp_path / "still.toml"
    path.write_text(STILL_SCENE)
    return path
