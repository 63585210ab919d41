"""reflow run, reflow scenes and reflow animate."""

import shutil
from pathlib import Path
from xml.etree import ElementTree

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

import reflow
from reflow.cli import main
from reflow.io.checkpoint import read
from reflow.io.diagnostics import DiagnosticsLog

SCENE = """
[grid]
width = 48
height = 32
[run]
steps = 120
[[sources]]
position = [8, 20]
radius = 3
velocity = [0.4, 0.0]
colour = [0.1, 0.9, 0.2]
[[sinks]]
position = [44, 3]
size = [6, 4]
[output.video]
file = "out/run.mp4"
every = 10
[output.diagnostics]
file = "out/run.csv"
every = 20
[[output.frames]]
format = "vti"
folder = "out/vti"
every = 60
fields = ["mass", "velocity", "vorticity"]
[[output.frames]]
format = "npz"
folder = "out/npz"
every = 40
[output.checkpoints]
folder = "out/ckpt"
every = 60
keep = 5
"""


def test_run_writes_every_output_and_resumes_exactly(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SCENE)
    assert main(["run", "s.toml", "--quiet"]) == 0
    assert iio.imread("out/run.mp4", index=None).shape == (12, 32, 48, 3)
    log = DiagnosticsLog.read("out/run.csv")
    assert list(log["step"]) == [0, 20, 40, 60, 80, 100, 120]
    assert np.abs(log["accounting_error"]).max() < 1e-5 * log["mass"].max()
    assert len(list((tmp_path / "out/vti").glob("*.vti"))) == 2 and (tmp_path / "out/vti/reflow.pvd").exists()
    assert len(list((tmp_path / "out/npz").glob("*.npz"))) == 3
    _, final = read("out/ckpt/checkpoint_0000000120.npz")
    # resume from the middle checkpoint into other outputs: the end state is the same, bit for bit
    (tmp_path / "s.toml").write_text(SCENE.replace("out/", "again/"))
    assert main(["run", "s.toml", "--resume", "out/ckpt/checkpoint_0000000060.npz", "--quiet"]) == 0
    _, again = read("again/ckpt/checkpoint_0000000120.npz")
    for name in ("motion", "matter", "ledger"):
        assert np.array_equal(final[name], again[name]), name
    # a damaged series is refused before the run, which would have rewritten it without its earlier frames
    series = tmp_path / "again/vti/reflow.pvd"
    series.write_bytes(series.read_bytes()[:120])
    outputs = {path: path.read_bytes() for path in (tmp_path / "again").rglob("*") if path.is_file()}
    assert main(["run", "s.toml", "--resume", "out/ckpt/checkpoint_0000000060.npz", "--quiet"]) == 2
    assert "its reflow.pvd cannot be read" in capsys.readouterr().err
    assert {path: path.read_bytes() for path in (tmp_path / "again").rglob("*") if path.is_file()} == outputs


def test_a_resumed_run_continues_its_diagnostics_log(tmp_path, monkeypatch):
    """Resumed into the same outputs, the log keeps the rows before the checkpoint and the
    accounting error keeps its baseline: the log reads as the uninterrupted run's, its times too,
    also from a checkpoint between two of its rows."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SCENE.replace("every = 60\nkeep", "every = 30\nkeep") + "[params]\ndt = 0.7\n")
    assert main(["run", "s.toml", "--quiet"]) == 0
    whole = DiagnosticsLog.read("out/run.csv")
    npz_steps = [int(np.load(f)["step"]) for f in sorted((tmp_path / "out/npz").glob("*.npz"))]
    for checkpoint in ("out/ckpt/checkpoint_0000000090.npz", "out/ckpt/checkpoint_0000000060.npz"):
        assert main(["run", "s.toml", "--resume", checkpoint, "--quiet"]) == 0
        resumed = DiagnosticsLog.read("out/run.csv")
        assert list(resumed["step"]) == list(whole["step"])
        for column in ("time", "mass", "injected", "accounting_error"):
            assert np.array_equal(resumed[column], whole[column]), column
    # the frames go on being numbered from the checkpoint's step; the video's part goes beside it
    assert [int(np.load(f)["step"]) for f in sorted((tmp_path / "out/npz").glob("*.npz"))] == npz_steps
    assert iio.imread("out/run.mp4", index=None).shape[0] == 12
    assert iio.imread("out/run-from-step-60.mp4", index=None).shape[0] == 6
    listed = (tmp_path / "out/vti/reflow.pvd").read_text()
    assert "frame_00000.vti" in listed and "frame_00001.vti" in listed


def test_a_resume_that_changes_the_steps_between_frames_keeps_the_earlier_frames_in_order(tmp_path, monkeypatch):
    """The frames up to the checkpoint's step are kept, the later ones replaced, whatever either
    run's steps between frames (scenes.md: a resume may change [output])."""
    monkeypatch.chdir(tmp_path)
    frames = "[[output.frames]]\nformat = '{}'\nfolder = 'out/{}'\nevery = {}\n"
    video = "[output.video]\nfile = 'out/png/'\nevery = {}\n"
    scene = "[grid]\nwidth = 24\nheight = 16\n[run]\nsteps = 60\n[[sources]]\nposition = [6, 8]\nradius = 2\n"
    scene += "[output.checkpoints]\nfolder = 'ckpt'\nevery = 30\n"

    def steps_of_frames():
        npz = sorted((tmp_path / "out/npz").glob("*.npz"))
        listed = ElementTree.parse(tmp_path / "out/vti/reflow.pvd").getroot().iter("DataSet")
        vti = [(entry.get("file"), float(entry.get("timestep"))) for entry in listed]
        assert [Path(name).name for name, _ in vti] == [path.with_suffix(".vti").name for path in npz]
        assert sorted(path.name for path in (tmp_path / "out/vti").glob("*.vti")) == [Path(p).name for p, _ in vti]
        return [int(np.load(path)["step"]) for path in npz], [time for _, time in vti]

    for first, then, expected in (
        (10, 4, [10, 20, 30, 32, 36, 40, 44, 48]),
        (4, 10, [4, 8, 12, 16, 20, 24, 28, 40, 50]),
    ):
        shutil.rmtree(tmp_path / "out", ignore_errors=True)
        every = lambda e: frames.format("npz", "npz", e) + frames.format("vti", "vti", e) + video.format(e)
        (tmp_path / "s.toml").write_text(scene + every(first))
        assert main(["run", "s.toml", "--quiet"]) == 0
        (tmp_path / "s.toml").write_text(scene.replace("steps = 60", "steps = 50") + every(then))
        assert main(["run", "s.toml", "--resume", "ckpt/checkpoint_0000000030.npz", "--quiet"]) == 0
        assert steps_of_frames() == (expected, [float(step) for step in expected])  # dt = 1
        pictures = sorted((tmp_path / "out/png").glob("*.png"))  # a video written as a folder of PNG frames
        assert [int(Image.open(path).text["step"]) for path in pictures] == expected
        assert [path.name for path in pictures] == [f"frame_{n:05d}.png" for n in range(len(expected))]


def test_resume_without_a_scene_file_uses_the_saved_scene(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SCENE)
    assert main(["run", "s.toml", "--quiet"]) == 0
    log = (tmp_path / "out/run.csv").read_bytes()
    # a step the run has passed is refused before any output is opened: the log keeps its later rows
    assert main(["run", "--resume", "out/ckpt/checkpoint_0000000060.npz", "--steps", "60", "--quiet"]) == 2
    assert "steps = 60 is not allowed: the run is at step 60 already" in capsys.readouterr().err
    assert (tmp_path / "out/run.csv").read_bytes() == log
    (tmp_path / "out/ckpt/checkpoint_0000000120.npz").unlink()
    assert main(["run", "--resume", "out/ckpt/checkpoint_0000000060.npz", "--quiet"]) == 0
    assert (tmp_path / "out/ckpt/checkpoint_0000000120.npz").exists()


def test_resume_takes_the_scene_of_its_grid_from_any_folder(tmp_path, monkeypatch, capsys):
    """The saved scene's images and masks are found from another working folder; a scene of
    another grid is refused."""
    (tmp_path / "sub").mkdir()
    wall = np.zeros((32, 48), bool)
    wall[10:14, 20:24] = True
    np.save(tmp_path / "sub/wall.npy", wall)
    masked = SCENE + '[[obstacles]]\nshape = "mask"\nfile = "wall.npy"\n'
    (tmp_path / "sub/s.toml").write_text(masked)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "sub/s.toml", "--steps", "60", "--quiet"]) == 0
    checkpoint = str(tmp_path / "out/ckpt/checkpoint_0000000060.npz")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")
    assert main(["run", "--resume", checkpoint, "--steps", "80", "--quiet"]) == 0
    (tmp_path / "wide.toml").write_text(SCENE.replace("width = 48", "width = 64"))
    assert main(["run", str(tmp_path / "wide.toml"), "--resume", checkpoint, "--quiet"]) == 2
    assert "it holds a run of a 48 x 32 (2D) scene, the scene is 64 x 32 (2D)" in capsys.readouterr().err
    # the same grid with other physics would be ignored: refused; other outputs and steps are the scene's to change
    heavy = masked.replace('file = "wall.npy"', 'file = "none.npy"') + "[params]\nviscosity = 0.0\n"
    (tmp_path / "sub/heavy.toml").write_text(heavy)
    np.save(tmp_path / "sub/none.npy", np.zeros_like(wall))
    assert main(["run", str(tmp_path / "sub/heavy.toml"), "--resume", checkpoint, "--quiet"]) == 2
    assert "its run has other params, obstacles than the scene" in capsys.readouterr().err
    (tmp_path / "sub/longer.toml").write_text(masked.replace("steps = 120", "steps = 70"))
    # by a relative path: its mask's path is not the saved scene's, the file is
    assert main(["run", "../sub/longer.toml", "--resume", checkpoint, "--quiet"]) == 0
    # a copy of the scene's folder holds the same files
    shutil.copytree(tmp_path / "sub", tmp_path / "copy")
    assert main(["run", "../copy/s.toml", "--resume", checkpoint, "--quiet"]) == 0


def test_run_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text("[grid]\nwidth = -1\nheight = 4\n")
    assert main(["run", "bad.toml"]) == 2
    assert "bad.toml: grid.width = -1 is not allowed" in capsys.readouterr().err
    (tmp_path / "tall.toml").write_text("[grid]\nwidth = 4\nheight = 1048576\n")  # within the schema, not the device
    assert main(["run", "tall.toml"]) == 2
    assert "tall.toml: grid: height = 1048576 is not allowed" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert main(["run", "--resume", "missing.npz"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["run", "--resume", "missing.npz", "--size", "64x48"]) == 2
    assert "size = 64x48 is not allowed with --resume" in capsys.readouterr().err


@pytest.mark.parametrize(
    "output,message",
    [
        ("[output.video]\nfile = 'taken'\n", "output.video.file = 'taken' is not allowed: it is a file; give a folder"),
        ("[output.video]\nfile = 'folder.mp4'\n", "output.video.file = 'folder.mp4' is not allowed: it is a folder"),
        ("[[output.frames]]\nformat = 'npz'\nfolder = 'taken'\n", "output.frames[0].folder = 'taken' is not allowed"),
        (
            "[output.checkpoints]\nfolder = 'taken'\n",
            "output.checkpoints.folder = 'taken' is not allowed: it is a file",
        ),
        ("[output.diagnostics]\nfile = 'folder.mp4'\n", "output.diagnostics.file = 'folder.mp4' is not allowed"),
        (
            "[output.checkpoints]\nfolder = 'taken/sub'\n",
            "output.checkpoints.folder = 'taken/sub' is not allowed: 'taken' is a file",
        ),
        (
            "[output.video]\nfile = 'same.gif'\n[output.diagnostics]\nfile = 'same.gif'\n",
            "output.video.file = 'same.gif' is not allowed: output.diagnostics.file is there too",
        ),
        (
            "[output.diagnostics]\nfile = 'log'\n[[output.frames]]\nformat = 'npz'\nfolder = 'log/frames'\n",
            "output.frames[0].folder = 'log/frames' is not allowed: 'log' is the file of output.diagnostics.file",
        ),
        (
            "[output.video]\nfile = 'v.gif'\n[output.diagnostics]\nfile = 'v.gif/log.csv'\n",
            "output.diagnostics.file = 'v.gif/log.csv' is not allowed: 'v.gif' is the file of output.video.file",
        ),
        (
            "[output.video]\nfile = 'png/'\n[output.diagnostics]\nfile = 'png/frame_00000.png'\n",
            "output.video.file = 'png/' is not allowed: it would write over output.diagnostics.file (frame_00000.png)",
        ),
        (
            "[[output.frames]]\nformat = 'vti'\nfolder = 'vti'\n[output.diagnostics]\nfile = 'vti/reflow.pvd'\n",
            "output.frames[0].folder = 'vti' is not allowed: it would write over output.diagnostics.file (reflow.pvd)",
        ),
        (
            "[output.diagnostics]\nfile = 's.toml'\n",
            "output.diagnostics.file = 's.toml' is not allowed: the scene file",
        ),
        (
            "[[output.frames]]\nformat = 'vti'\nfolder = 'out'\n[[output.frames]]\nformat = 'vti'\nfolder = 'out/'\n",
            "output.frames[1].folder = 'out/' is not allowed: output.frames[0].folder writes files of the same names there",
        ),
        (
            '[output.diagnostics]\nfile = "a\\u0000b.csv"\n',
            "output.diagnostics.file = 'a\\x00b.csv' is not allowed: it holds a NUL character",
        ),
        (
            "[output.diagnostics]\nfile = 'link/run.csv'\n",
            "output.diagnostics.file = 'link/run.csv' is not allowed: 'link' is a link to nothing ('nowhere')",
        ),
        (
            "[[output.frames]]\nformat = 'npz'\nfolder = 'link'\n",
            "output.frames[0].folder = 'link' is not allowed: 'link' is a link to nothing ('nowhere')",
        ),
    ],
)
def test_outputs_on_the_wrong_kind_of_path_are_refused(tmp_path, monkeypatch, capsys, output, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "taken").write_text("kept")
    (tmp_path / "folder.mp4").mkdir()
    (tmp_path / "link").symlink_to("nowhere")
    (tmp_path / "s.toml").write_text("[grid]\nwidth = 8\nheight = 8\n[run]\nsteps = 2\n" + output)
    assert main(["run", "s.toml", "--quiet"]) == 2
    assert f"s.toml: {message}" in capsys.readouterr().err
    assert (tmp_path / "taken").read_text() == "kept" and not any((tmp_path / "folder.mp4").iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["folder.mp4", "link", "s.toml", "taken"]  # nothing ran


def test_folder_outputs_share_a_folder_but_never_a_file_name(tmp_path, monkeypatch, capsys):
    """Frames of two formats and the PNGs of a video go into one folder; a video's PNGs that would
    replace the scene's own picture are refused before anything runs."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(tmp_path / "out" / "frame_00000.png")
    scene = (
        "[grid]\nwidth = 8\nheight = 8\n[run]\nsteps = 2\n"
        "[[fluid]]\nshape = 'image'\nfile = 'out/frame_00000.png'\n"
        "[[output.frames]]\nformat = 'npz'\nfolder = 'out'\nevery = 1\n"
        "[[output.frames]]\nformat = 'vti'\nfolder = 'out'\nevery = 1\n"
    )
    (tmp_path / "s.toml").write_text(scene + "[output.video]\nfile = 'out/'\nevery = 1\n")
    assert main(["run", "s.toml", "--quiet"]) == 2
    assert (
        "s.toml: output.video.file = 'out/' is not allowed: it would write over fluid[0].file (frame_00000.png)"
        in capsys.readouterr().err
    )
    (tmp_path / "s.toml").write_text(scene)
    assert main(["run", "s.toml", "--quiet"]) == 0
    written = sorted(p.name for p in (tmp_path / "out").iterdir())
    frames = [f"frame_0000{i}.{suffix}" for i in (0, 1) for suffix in ("npz", "vti")]  # after steps 1 and 2
    assert written == sorted(["frame_00000.png", *frames, "reflow.pvd"])


def test_a_video_that_cannot_be_encoded_or_gets_no_frame_is_said_before_the_run(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    scene = "[grid]\nwidth = 260\nheight = 4\n[run]\nsteps = 2000\n[output.diagnostics]\nfile = 'd.csv'\n"
    (tmp_path / "wide.toml").write_text(scene + "[output.video]\nfile = 'v.mp4'\nevery = 2000\nscale = 64\n")
    assert main(["run", "wide.toml", "--quiet"]) == 2
    assert "wide.toml: output.video.file = 'v.mp4' is not allowed: its frames are 16640 x 256 pixels" in (
        capsys.readouterr().err
    )
    assert not (tmp_path / "d.csv").exists()  # refused before the run began
    late = "[[output.frames]]\nformat = 'npz'\nfolder = 'f'\nevery = 5\n[output.checkpoints]\nfolder = 'c'\nevery = 8\n"
    (tmp_path / "short.toml").write_text(scene + "[output.video]\nfile = 'v.mp4'\nevery = 10\n" + late)
    assert main(["run", "short.toml", "--steps", "4", "--quiet"]) == 0
    due = "reflow run: warning: short.toml: {} gets no {}: its first is due at step {}, after the run's last, 4"
    assert capsys.readouterr().err.splitlines()[:3] == [
        due.format("output.video.file = 'v.mp4'", "frame", 10),
        due.format("output.frames[0].folder = 'f'", "frame", 5),
        due.format("output.checkpoints.folder = 'c'", "checkpoint", 8),
    ]
    assert not (tmp_path / "v.mp4").exists()
    assert not (tmp_path / "f").exists() and not (tmp_path / "c").exists()  # folders that get nothing are not made
    assert main(["demo", "--size", "3x3", "--frames", "1", "--out", "frames/", "--quiet"]) == 2
    assert not (tmp_path / "frames").exists()


def test_scenes_lists_the_builtins(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for name in ("two-sources", "dam-break", "image", "obstacles", "mixing", "two-sources-3d", "dam-break-3d"):
        assert name in out
    assert main(["scenes", "--show", "dam-break"]) == 0
    assert "[grid]" in capsys.readouterr().out


def test_animate_first_frame_resembles_the_image(tmp_path, capsys):
    ys, xs = np.mgrid[0:60, 0:80]
    picture = np.stack([xs * 3, ys * 4, np.full_like(xs, 128)], axis=-1).astype(np.uint8)
    picture[20:40, 30:50] = (250, 250, 20)
    Image.fromarray(picture).save(tmp_path / "photo.png")
    out = tmp_path / "photo.mp4"
    assert (
        main(["animate", str(tmp_path / "photo.png"), "-o", str(out), "--frames", "4", "--width", "80", "--quiet"]) == 0
    )
    first = iio.imread(out, index=0).astype(float)
    assert first.shape == (60, 80, 3)
    correlation = np.corrcoef(first.ravel(), picture.astype(float).ravel())[0, 1]
    assert correlation > 0.9
    Image.fromarray(picture[:33, :47]).save(tmp_path / "odd.png")  # an MP4's sides are even
    assert (
        main(["animate", str(tmp_path / "odd.png"), "-o", str(out), "--frames", "2", "--width", "47", "--quiet"]) == 0
    )
    assert iio.imread(out, index=0).shape == (34, 48, 3)
    assert f"wrote {out}: 2 frames of 48x34 from" in capsys.readouterr().out


def test_animate_refuses_a_bad_image(tmp_path, capsys):
    (tmp_path / "x.jpg").write_bytes(b"JFIF? no")
    assert main(["animate", str(tmp_path / "x.jpg"), "--quiet"]) == 2
    assert "not an image Pillow can read" in capsys.readouterr().err
    Image.fromarray(np.full((8, 8, 3), 200, np.uint8)).save(tmp_path / "p.gif")
    Image.fromarray(np.zeros((8, 8, 3), np.uint8)).save(tmp_path / "black.png")
    for argv, message in (
        (
            ["animate", str(tmp_path / "nope.png"), "--size", "24x16"],
            f"image = '{tmp_path / 'nope.png'}' is not allowed: no such file",
        ),
        (["animate", str(tmp_path), "--size", "24x16"], "is not allowed: not a file"),
        (
            ["animate", str(tmp_path / "p.gif"), "-o", str(tmp_path / "p.gif")],
            "it is the image; give the video another name",
        ),
        (  # said in animate's own terms, not those of the scene it makes
            ["animate", str(tmp_path / "black.png"), "--mass", "brightness", "--width", "8", "--frames", "1"],
            (
                f"error: image = '{tmp_path / 'black.png'}' is not allowed: the picture is transparent or black "
                "everywhere, so --mass = 'brightness' gives no fluid"
            ),
        ),
    ):
        assert main([*argv, "--quiet"]) == 2
        assert message in capsys.readouterr().err


def test_animate_with_a_chosen_force_field(tmp_path, capsys):
    Image.fromarray(np.full((20, 30, 3), 200, np.uint8)).save(tmp_path / "grey.png")
    field = np.zeros((20, 30, 2))
    field[..., 0] = 0.01
    np.save(tmp_path / "wind.npy", field)
    args = ["animate", str(tmp_path / "grey.png"), "-o", str(tmp_path / "a.gif"), "--frames", "2", "--width", "30"]
    assert main([*args, "--force", str(tmp_path / "wind.npy"), "--quiet"]) == 0
    np.save(tmp_path / "wrong.npy", np.zeros((5, 5, 2)))
    assert main([*args, "--force", str(tmp_path / "wrong.npy"), "--quiet"]) == 2
    assert "wrong.npy' is not allowed: it holds an array of shape (5, 5, 2); expected (H, W, 2) = (20, 30, 2)" in (
        capsys.readouterr().err
    )


SCENE_3D = """
[grid]
width = 40
height = 32
depth = 24
units = "fraction"
[params]
gravity = [0.0, -0.01]
[run]
steps = 40
[[fluid]]
shape = "box"
position = [0.25, 0.3, 0.5]
size = [0.5, 0.6, 1.0]
[[sources]]
position = [0.1, 0.8, 0.5]
radius = 0.1
velocity = [0.3, 0.0, 0.0]
[[obstacles]]
shape = "sphere"
position = [0.7, 0.3, 0.5]
radius = 0.2
[output.diagnostics]
file = "out/run.csv"
every = 10
[[output.frames]]
format = "vti"
folder = "out/vti"
every = 20
[output.checkpoints]
folder = "out/ckpt"
every = 20
"""


def test_run_a_3d_scene_at_another_size_and_resume_exactly(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(SCENE_3D)
    assert main(["run", "s.toml", "--size", "20x16x12", "--quiet"]) == 0
    assert "40 steps on 20x16x12" in capsys.readouterr().out
    log = DiagnosticsLog.read("out/run.csv")
    assert list(log["step"]) == [0, 10, 20, 30, 40] and "momentum_z" in log
    assert np.abs(log["accounting_error"]).max() < 1e-5 * log["mass"].max()
    assert sorted(p.name for p in (tmp_path / "out/vti").iterdir()) == [
        "frame_00000.vti",
        "frame_00001.vti",
        "reflow.pvd",
    ]
    meta, final = read("out/ckpt/checkpoint_0000000040.npz")
    assert (meta["width"], meta["height"], meta["depth"]) == (20, 16, 12) and final["solid"].any()
    (tmp_path / "s.toml").write_text(SCENE_3D.replace("out/", "again/"))
    assert main(["run", "s.toml", "--resume", "out/ckpt/checkpoint_0000000020.npz"]) == 0
    assert "resuming 20 x 16 x 12 (3D) grid at step 20" in capsys.readouterr().out
    _, again = read("again/ckpt/checkpoint_0000000040.npz")
    for name in ("motion", "matter", "ledger"):
        assert np.array_equal(final[name], again[name]), name


def test_3d_run_errors(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "video.toml").write_text(SCENE_3D + "[output.video]\nfile = 'out/run.mp4'\nmode = 'vorticity'\n")
    assert main(["run", "video.toml"]) == 2
    assert "output.video.mode = 'vorticity' is not allowed: choose one of" in capsys.readouterr().err
    (tmp_path / "s.toml").write_text(SCENE_3D)
    assert main(["run", "s.toml", "--size", "20x16"]) == 2
    assert "size = 20x16 is not allowed: the scene is 3D, give WxHxD" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # argparse refuses it
        main(["run", "s.toml", "--size", "20x16x12x2"])
    assert "expected WIDTHxHEIGHT, or WIDTHxHEIGHTxDEPTH in 3D" in capsys.readouterr().err
    assert main(["run", "s.toml", "--size", "16x12x10", "--steps", "20", "--quiet"]) == 0
    (tmp_path / "flat.toml").write_text(SCENE)
    assert main(["run", "flat.toml", "--resume", "out/ckpt/checkpoint_0000000020.npz"]) == 2
    assert "it holds a 16 x 12 x 10 (3D) grid, the scene is 2D" in capsys.readouterr().err


def test_a_run_on_one_gpu_neither_needs_nor_starts_mpi(tmp_path):
    """mpi4py is optional (reflow[mpi]), and importing it initialises MPI."""
    import subprocess
    import sys

    probe = (
        "import sys\nfrom reflow.cli import main\n"
        "assert main(['run', 'two-sources', '--size', '32x24', '--steps', '2', '--quiet']) == 0\n"
        "print('mpi4py' in sys.modules)\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, capture_output=True, text=True, check=True, timeout=120
    )
    assert done.stdout.splitlines()[-1] == "False", done.stdout + done.stderr


def test_a_resume_is_refused_where_an_obstacle_picture_changed_since(tmp_path, monkeypatch, capsys):
    """The scene's text is the same, its picture is not (the checkpoint keeps what it held); without a
    scene file the checkpoint's own scene and walls go on. Obstacles edited after the build (as the
    viewer's tools do) are the checkpoint's and resume."""
    monkeypatch.chdir(tmp_path)

    def walls(rows):
        pixels = np.zeros((12, 16, 4), np.uint8)
        pixels[:rows, :, 3] = 255
        Image.fromarray(pixels).save(tmp_path / "walls.png")

    walls(3)
    (tmp_path / "s.toml").write_text(
        "[grid]\nwidth = 16\nheight = 12\n[[obstacles]]\nshape = 'image'\nfile = 'walls.png'\nselect = 'alpha'\n"
        "[[fluid]]\nposition = [8, 8]\nsize = [4, 4]\n[run]\nsteps = 6\n[output.checkpoints]\nfolder = 'ck'\nevery = 2\n"
    )
    assert main(["run", "s.toml", "--quiet"]) == 0
    edited = reflow.Simulation.load("ck/checkpoint_0000000002.npz")
    solid = edited.obstacles.copy()
    solid[6, 1] = True
    edited.set_obstacles(solid)
    edited.save("edited.npz")
    assert main(["run", "s.toml", "--resume", "edited.npz", "--quiet"]) == 0
    walls(5)
    assert main(["run", "s.toml", "--resume", "ck/checkpoint_0000000002.npz", "--quiet"]) == 2
    assert "other obstacles (a picture or mask of theirs is another now)" in capsys.readouterr().err
    assert main(["run", "--resume", "ck/checkpoint_0000000002.npz", "--quiet"]) == 0
    _, resumed = read("ck/checkpoint_0000000006.npz")
    assert resumed["solid"].sum() == 3 * 16


LOGGED = """
[grid]
width = 24
height = 16
[run]
steps = 60
[params]
viscosity = {viscosity}
[[sources]]
position = [6, 8]
radius = 2
velocity = [0.3, 0.0]
[output.diagnostics]
file = "{log}"
every = 10
[[output.frames]]
format = "{frames}"
folder = "out/frames"
every = 10
[output.video]
file = "out/png/"
every = 10
[output.checkpoints]
folder = "{checkpoints}"
every = 20
"""


def test_a_resume_into_another_runs_log_is_refused_and_keeps_it(tmp_path, monkeypatch, capsys):
    """A log whose row at the checkpoint's step another run wrote (other physics) would splice two
    runs into one ledger: refused before the run, the log kept."""
    monkeypatch.chdir(tmp_path)
    scene = {"log": "out/run.csv", "frames": "npz", "checkpoints": "ck"}
    (tmp_path / "a.toml").write_text(LOGGED.format(viscosity=0.1, **scene))
    assert main(["run", "a.toml", "--quiet"]) == 0
    (tmp_path / "b.toml").write_text(LOGGED.format(viscosity=0.2, **scene | {"log": "b.csv", "checkpoints": "bk"}))
    assert main(["run", "b.toml", "--steps", "40", "--quiet"]) == 0
    (tmp_path / "b.toml").write_text(LOGGED.format(viscosity=0.2, **scene | {"checkpoints": "bk"}))
    log = (tmp_path / "out/run.csv").read_bytes()
    capsys.readouterr()
    assert main(["run", "b.toml", "--resume", "bk/checkpoint_0000000040.npz", "--quiet"]) == 2
    error = capsys.readouterr().err
    assert "the log out/run.csv is another run's: at step 40 it records " in error
    assert "to start a log at step 40" in error
    assert (tmp_path / "out/run.csv").read_bytes() == log
    # the same run's log is continued (its row at step 40 is the checkpoint's)
    assert main(["run", "a.toml", "--resume", "ck/checkpoint_0000000040.npz", "--quiet"]) == 0
    assert (tmp_path / "out/run.csv").read_bytes() == log


@pytest.mark.parametrize("frames", ["npz", "vti"])
def test_a_resume_after_outputs_that_stop_short_of_its_checkpoint_says_so(tmp_path, monkeypatch, capsys, frames):
    """Outputs of a run interrupted before the checkpoint's step (or of a fresh run started by
    mistake over them) miss the steps between: a resume says which, and goes on."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(LOGGED.format(viscosity=0.1, log="out/run.csv", frames=frames, checkpoints="ck"))
    assert main(["run", "s.toml", "--quiet"]) == 0
    capsys.readouterr()
    assert main(["run", "s.toml", "--resume", "ck/checkpoint_0000000040.npz", "--quiet"]) == 0
    assert "stops short" not in capsys.readouterr().err
    shutil.copy("ck/checkpoint_0000000060.npz", "kept.npz")
    assert main(["run", "s.toml", "--steps", "20", "--quiet"]) == 0  # a fresh run over the outputs
    assert main(["run", "s.toml", "--resume", "kept.npz", "--steps", "70", "--quiet"]) == 0
    error = capsys.readouterr().err
    for output in ("output.diagnostics.file = 'out/run.csv'", "output.frames[0].folder = 'out/frames'"):
        assert f"{output} stops short of the checkpoint's step 60" in error
    assert "output.video.file = 'out/png/' stops short" in error


def test_a_resume_where_a_killed_run_left_its_log_hidden_says_where(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "s.toml").write_text(LOGGED.format(viscosity=0.1, log="out/run.csv", frames="npz", checkpoints="ck"))
    assert main(["run", "s.toml", "--steps", "40", "--quiet"]) == 0
    (tmp_path / "out/run.csv").rename(tmp_path / "out/.run.csv-k1ll3d.partial")  # as a SIGKILL leaves it
    capsys.readouterr()
    assert main(["run", "s.toml", "--resume", "ck/checkpoint_0000000040.npz", "--quiet"]) == 0
    error = capsys.readouterr().err
    assert "output.diagnostics.file = 'out/run.csv' is missing, and 'out/.run.csv-k1ll3d.partial' beside it" in error
