"""The command line: every command has --help, the demo writes playable video."""

import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest

from reflow.cli import main


def test_demo_writes_a_playable_mp4(tmp_path, capsys):
    out = tmp_path / "demo.mp4"
    assert main(["demo", "--frames", "30", "--size", "128x128", "--out", str(out), "--quiet"]) == 0
    frames = iio.imread(out, index=None)
    assert frames.shape == (30, 128, 128, 3)
    assert frames[-1].max() > 0  # fluid is drawn
    assert "accounting error" in capsys.readouterr().out


def test_demo_3d_writes_both_scenes(tmp_path, capsys):
    out = tmp_path / "demo3d.mp4"
    argv = ["demo", "--3d", "--frames", "3", "--steps-per-frame", "4", "--size", "16x12x10", "--picture", "64x48"]
    assert main([*argv, "--out", str(out), "--quiet"]) == 0
    frames = iio.imread(out, index=None)
    assert frames.shape == (6, 48, 64, 3)  # two scenes of 3 frames
    assert frames[2].max() > 0 and frames[5].max() > 0  # fluid is drawn in both
    printed = capsys.readouterr().out
    assert "two-sources-3d: 16 x 12 x 10 grid" in printed and "dam-break-3d: 16 x 12 x 10 grid" in printed


@pytest.mark.parametrize(
    "argv,message",
    [
        (["demo", "--3d", "--size", "40x30"], "size = 40x30 is not allowed: the demo is 3D, give WxHxD"),
        (["demo", "--size", "40x30x20"], "size = 40x30x20 is not allowed: the demo is 2D"),
        (["demo", "--3d", "--mode", "vorticity"], "mode = 'vorticity' is not allowed in 3D"),
    ],
)
def test_demo_refuses_sizes_and_modes_of_the_other_dimension(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("out,count", [("demo.gif", 5), ("frames/", 5)])
def test_demo_writes_gif_and_png_folders(tmp_path, out, count):
    target = tmp_path / out
    assert (
        main(["demo", "--frames", str(count), "--size", "40x30", "--out", str(target), "--scale", "2", "--quiet"]) == 0
    )
    if out.endswith("/"):
        files = sorted(target.glob("frame_*.png"))
        assert len(files) == count and iio.imread(files[0]).shape == (60, 80, 3)
    else:
        frames = iio.imread(target, index=None)
        assert frames.shape[0] == count and frames.shape[1:3] == (60, 80)


@pytest.mark.parametrize(
    "argv,message",
    [
        (["demo", "--size", "12"], "WIDTHxHEIGHT"),
        (["demo", "--size", "0x10"], ">= 1"),
        (["demo", "--frames", "-3"], "expected an integer in [1, 1000000000]"),
        (["demo", "--scale", "100000"], "argument --scale: '100000' is not allowed: expected an integer in [1, 64]"),
        (["demo", "--fps", "1000"], "argument --fps: '1000' is not allowed: expected an integer in [1, 240]"),
        (["animate", "x.png", "--stir", "-1"], "argument --stir: '-1' is not allowed"),
        (["animate", "x.png", "--seed", "-1"], "argument --seed: '-1' is not allowed"),
        (["animate", "x.png", "--gravity", "1e9"], "argument --gravity: '1e9' is not allowed: expected a number in"),
        (
            ["animate", "x.png", "--stir", "1e9"],
            "argument --stir: '1e9' is not allowed: expected a number in [0, 1e+06]",
        ),
        (["animate", "x.png", "--width", "8", "--size", "8x8"], "not allowed with argument --width"),
        (["demo", "--frames", "²"], "argument --frames: '²' is not allowed: expected an integer in [1, 1000000000]"),
        (["demo", "--bogus"], "unrecognized arguments: --bogus (see reflow demo --help)"),
        (["run", "x", "--steps=--5"], "argument --steps: '--5' is not allowed: expected an integer in [1, "),
    ],
)
def test_demo_bad_arguments(argv, message, capsys):
    """Refused in one line, as every error is, naming where the usage is."""
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and message in err
    assert err.count("\n") == 1 and err.startswith(f"reflow {argv[0]}: error: ") and "--help)" in err


def test_demo_bad_output(capsys, tmp_path):
    assert main(["demo", "--out", str(tmp_path / "demo.avi"), "--quiet"]) == 2
    assert ".mp4 or .gif" in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv,message",
    [
        (["demo", "--picture", "16x16"], "picture = 16x16 is not allowed without --3d"),
        (["demo", "--out", ""], "--out = '' is not allowed"),
        (["demo", "--out", "{tmp}/d.mp4"], "--out = '{tmp}/d.mp4' is not allowed: it is a folder; give the video"),
        (["demo", "--size", "4x4"], "--size = 4x4 is not allowed: two-sources: sources[0].position"),
        (["animate", "x.png", "-o", "x.avi"], "--out = 'x.avi' is not allowed: expected a .mp4 or .gif file"),
        (["view", "dam-break", "--width", "40"], "width = 40 is not allowed with 'dam-break': --width is for an image"),
        (["view", "--screenshots", "{tmp}/file"], "screenshots = '{tmp}/file' is not allowed: it is a file"),
        (["plot", "{tmp}"], "csv = '{tmp}' is not allowed: it is a folder"),
        (["view", "--window", "20000x20000"], "window = 20000x20000 is not allowed: its sides must lie in [1, 8192]"),
        (["view", "--checkpoints", "{tmp}/link"], "is a link to nothing ('nowhere')"),
        (["validate", "budget", "--out", ""], "out = '' is not allowed: give a folder for the plots"),
        (
            ["animate", "x.png", "--frames", "10000000", "--steps-per-frame", "1000000"],
            "--frames x --steps-per-frame = 10000000000000 is not allowed",
        ),
    ],
)
def test_options_that_would_be_ignored_or_fail_later_are_refused(argv, message, capsys, tmp_path):
    """Said before anything runs, in one line naming the option, exit 2."""
    from PIL import Image

    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(tmp_path / "x.png")
    (tmp_path / "file").write_text("")
    (tmp_path / "d.mp4").mkdir()
    (tmp_path / "link").symlink_to("nowhere")
    argv = [part.replace("{tmp}", str(tmp_path)).replace("x.png", str(tmp_path / "x.png")) for part in argv]
    assert main([*argv, "--quiet"] if argv[0] in ("demo", "animate") else argv) == 2
    error = capsys.readouterr().err
    assert message.replace("{tmp}", str(tmp_path)) in error and error.count("\n") == 1


def test_an_output_that_cannot_be_written_is_refused_before_the_run_in_one_line(capsys, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    runs = [
        (["demo", "--frames", "2", "--size", "16x12", "--out", str(blocker / "demo.mp4")], f"{str(blocker)!r}"),
        (["demo", "--frames", "2", "--size", "16x12", "--out", "/proc/demo.mp4"], "'/proc' cannot be written"),
        (["bench", "--sizes", "16x16", "--steps", "1", "--markdown", "/proc/b.md"], "'/proc' cannot be written"),
    ]
    for argv, message in runs:
        assert main([*argv, "--quiet"]) == 2  # a bad argument: nothing ran
        error = capsys.readouterr().err
        assert error.startswith(f"reflow {argv[0]}: error: ") and error.count("\n") == 1 and message in error
    assert [p.name for p in tmp_path.iterdir()] == ["file"]


@pytest.mark.parametrize(
    "file,size,message",
    [
        (
            "wide.mp4",
            "300x40",
            "its frames are 19200 x 2560 pixels, and an MP4 (H.264) frame has sides of at most 16384",
        ),
        ("wide.gif", "1100x40", "its frames are 70400 x 2560 pixels, and a GIF frame has sides of at most 65535"),
    ],
)
def test_a_video_too_large_to_encode_is_refused_and_the_previous_file_kept(capsys, tmp_path, file, size, message):
    target = tmp_path / file
    target.write_text("kept")
    argv = ["demo", "--size", size, "--scale", "64", "--frames", "1", "--out", str(target), "--quiet"]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert target.read_text() == "kept" and [p.name for p in tmp_path.iterdir()] == [file]


def test_an_interrupted_command_is_one_line(capsys, monkeypatch):
    from reflow.cli import demo

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(demo, "run", interrupted)
    assert main(["demo"]) == 130
    assert capsys.readouterr().err == "reflow demo: interrupted\n"


def test_a_terminated_run_closes_its_outputs_as_an_interrupted_one(tmp_path, monkeypatch, capsys):
    """SIGTERM (a job scheduler's, a container's stop) ends a run as Ctrl+C does: the outputs
    close, no hidden temporary file stays, and the exit status is 128 + 15."""
    import os
    import signal

    import reflow

    (tmp_path / "run.csv").write_text("kept")
    (tmp_path / "s.toml").write_text(
        '[grid]\nwidth = 24\nheight = 16\n[run]\nsteps = 50\n[[fluid]]\nshape = "all"\n'
        '[output.video]\nfile = "run.mp4"\nevery = 1\n[output.diagnostics]\nfile = "run.csv"\nevery = 1\n'
    )
    step = reflow.Simulation.step

    def terminated_at_step_5(sim, n=1):
        step(sim, n)
        if sim.step_count == 5:
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(reflow.Simulation, "step", terminated_at_step_5)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "s.toml", "--quiet"]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == "reflow run: terminated\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv", "s.toml"]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_under_mpi_sigterm_is_left_to_kill(monkeypatch):
    """A rank waiting in a collective call would never run a Python handler, and its peers would wait for ever."""
    import signal

    from reflow.cli import demo

    seen = []
    monkeypatch.setattr(demo, "run", lambda args: seen.append(signal.getsignal(signal.SIGTERM)) or 0)
    assert main(["demo"]) == 0
    monkeypatch.setenv("PMI_SIZE", "2")
    assert main(["demo"]) == 0
    assert seen[0] is not signal.SIG_DFL and seen[1] is signal.SIG_DFL


def test_info_names_the_renderer(capsys):
    assert main(["info"]) == 0
    out = capsys.readouterr().out
    for field in ("renderer", "vendor", "OpenGL", "software", "largest grid"):
        assert field in out


@pytest.mark.parametrize("argv", [["--help"], ["demo", "--help"], ["info", "--help"], ["plot", "--help"]])
def test_every_command_has_help(argv):
    result = subprocess.run([sys.executable, "-m", "reflow", *argv], check=False, capture_output=True, text=True)
    assert result.returncode == 0 and "usage: reflow" in result.stdout


def test_failed_write_keeps_the_previous_file(tmp_path):
    from reflow.io import FrameWriter

    target = tmp_path / "clip.gif"
    frame = np.zeros((8, 8, 3), np.uint8)
    with FrameWriter(target, fps=10) as writer:
        writer.append(frame)
    before = target.read_bytes()
    with pytest.raises(RuntimeError), FrameWriter(target, fps=10) as writer:
        writer.append(frame + 255)
        raise RuntimeError("interrupted")
    assert target.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["clip.gif"]  # no temporary file left behind


def test_no_command_is_a_usage_error(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    assert err.startswith("usage: reflow") and "give a COMMAND" in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (["animate", "x.png", "--force", "f.npy", "--stir", "0.01"], "stir = 0.01 is not allowed with --force"),
        (["animate", "x.png", "--force", "f.npy", "--seed", "3"], "seed = 3 is not allowed with --force"),
        (["view", "--pixels-per-cell", "4"], "pixels-per-cell = 4 is not allowed with --grid fixed"),
    ],
)
def test_an_option_that_would_be_ignored_is_refused(capsys, argv, message):
    assert main(argv) == 2
    assert message in capsys.readouterr().err
