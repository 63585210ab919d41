"""Videos and folders of PNG frames: checked frames, and failed writes that keep the previous file."""

import errno
import re

import imageio.v2 as imageio
import numpy as np
import pytest
from PIL import Image, ImageSequence

from reflow.io import FrameWriter, video
from reflow.io.video import check_video_path, letterbox


def frames(rng, count=6, size=(24, 16)):
    return [rng.integers(0, 256, (size[1], size[0], 3), dtype=np.uint8) for _ in range(count)]


@pytest.mark.parametrize("fps,allowed", [("30", "real number"), (0, "(0, 1000]"), (float("nan"), "finite")])
def test_video_frame_rates_are_checked(tmp_path, fps, allowed):
    with pytest.raises(ValueError, match=r"fps = .* is not allowed") as error:
        FrameWriter(tmp_path / "v.mp4", fps=fps)
    assert allowed in str(error.value) and not (tmp_path / "v.mp4").exists()


def test_a_gif_is_refused_a_frame_rate_its_hundredths_of_a_second_cannot_keep(rng, tmp_path):
    with pytest.raises(ValueError, match=r"fps = 240 is not allowed: a GIF's frame times .* at most 50 for a GIF"):
        FrameWriter(tmp_path / "v.gif", fps=240)
    with pytest.raises(ValueError, match=r"fps = 0.001 is not allowed: a GIF holds a frame for at most 655.35 s"):
        FrameWriter(tmp_path / "v.gif", fps=0.001)
    with FrameWriter(tmp_path / "v.gif", fps=50) as writer:
        for frame in frames(rng, 3):
            writer.append(frame)
    with Image.open(tmp_path / "v.gif") as gif:
        assert gif.info["duration"] == 20


def test_a_gif_keeps_the_clock_of_its_frame_rate(rng, tmp_path):
    """30 fps is no whole number of hundredths a frame: 30, 40 and 30 ms, not 30 ms each (11 % fast)."""
    with FrameWriter(tmp_path / "v.gif", fps=30) as writer:
        for frame in frames(rng, 6):
            writer.append(frame)
    with Image.open(tmp_path / "v.gif") as gif:
        times = [page.info["duration"] for page in ImageSequence.Iterator(gif)]
    assert len(times) == 6 and sum(times) == 200 and set(times) == {30, 40}


def test_a_gif_holds_a_long_still_at_most_its_longest_frame_time(rng, tmp_path):
    """A GIF shows repeated frames as one, whose time is 16 bits of hundredths of a second: 700
    repeats at 1 fps are held 655.35 s, and the frames around them keep their times."""
    moving, still = frames(rng, 2, size=(8, 8))
    with FrameWriter(tmp_path / "v.gif", fps=1) as writer:
        for frame in [moving] + [still] * 700 + [moving]:
            writer.append(frame)
    with Image.open(tmp_path / "v.gif") as gif:
        times = [page.info["duration"] for page in ImageSequence.Iterator(gif)]
    assert times == [1000, 655_350, 1000]


@pytest.mark.parametrize("out", ["v.mp4", "v.gif", "frames/"])
def test_frames_are_checked(rng, tmp_path, out):
    with FrameWriter(tmp_path / out) as writer:
        writer.append(frames(rng, 1)[0])
        for bad, allowed in [
            (np.zeros((16, 24)), "expected \\(H, W, 3\\) uint8"),
            (np.zeros((16, 24, 3)), "expected \\(H, W, 3\\) uint8"),
            (np.zeros((16, 26, 3), np.uint8), "every frame is 24 x 16 pixels"),
        ]:
            with pytest.raises(ValueError, match=f"frame = .* is not allowed: {allowed}"):
                writer.append(bad)
        writer.append(frames(rng, 1)[0])
    assert writer.frames == 2


def test_a_video_that_ffmpeg_could_not_finish_keeps_the_previous_file(rng, tmp_path, monkeypatch):
    """ffmpeg that fills the disk writes a truncated file and says so only on its stderr."""
    path = tmp_path / "v.mp4"
    path.write_bytes(b"previous")
    real = imageio.get_writer

    def truncating_writer(target, **options):
        writer = real(target, **options)
        close = writer.close

        def close_and_truncate():
            close()
            with open(target, "r+b") as file:
                file.truncate(file.seek(0, 2) // 2)

        writer.close = close_and_truncate
        return writer

    monkeypatch.setattr(video.imageio, "get_writer", truncating_writer)
    with pytest.raises(OSError, match="the encoder could not finish the video") as error, FrameWriter(path) as writer:
        for frame in frames(rng, 30):
            writer.append(frame)
    assert error.value.filename == str(path)
    assert path.read_bytes() == b"previous" and sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


@pytest.mark.parametrize("out, written", [("v.gif", "v.gif"), ("frames/", "frames/frame_00000.png")])
def test_a_full_disk_keeps_the_previous_gif_or_png_frame(rng, tmp_path, monkeypatch, out, written):
    target = tmp_path / written
    target.parent.mkdir(exist_ok=True)
    target.write_bytes(b"previous")

    def half_written(image, file, *args, **options):
        if hasattr(file, "write"):  # a PNG frame: the open temporary
            file.write(b"half")
        else:  # the GIF: the temporary's path
            with open(file, "wb") as opened:
                opened.write(b"half")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Image.Image, "save", half_written)
    with pytest.raises(OSError, match="No space left on device") as error, FrameWriter(tmp_path / out) as writer:
        for frame in frames(rng, 3):
            writer.append(frame)
    assert error.value.filename == str(target)
    assert target.read_bytes() == b"previous"
    assert not [p for p in target.parent.iterdir() if p.name.startswith(".")]


def test_a_video_without_frames_keeps_the_previous_file(tmp_path):
    path = tmp_path / "v.mp4"
    path.write_bytes(b"previous")
    with FrameWriter(path) as writer:
        pass
    assert writer.frames == 0 and path.read_bytes() == b"previous"


def test_letterboxed_recording_frames():
    frame = np.full((50, 100, 3), 200, np.uint8)
    assert letterbox(frame, (100, 50)) is frame
    boxed = letterbox(frame, (100, 100))
    assert boxed.shape == (100, 100, 3)
    assert (boxed[:25] == 0).all() and (boxed[25:75] == 200).all() and (boxed[75:] == 0).all()


def test_a_folder_of_png_frames_replaces_an_earlier_runs_later_frames(tmp_path):
    frame = np.zeros((4, 6, 3), np.uint8)
    with FrameWriter(tmp_path / "frames") as writer:
        for _ in range(5):
            writer.append(frame)
    with FrameWriter(tmp_path / "frames", first=1) as writer:
        assert len(list((tmp_path / "frames").glob("*.png"))) == 5  # nothing goes before the first frame
        writer.append(frame)
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["frame_00000.png", "frame_00001.png"]


def test_no_video_goes_to_standard_output_or_to_a_name_that_is_only_a_suffix():
    for path, message in (
        ("-", "a video is not written to standard output"),
        (".gif", "give the .gif file a name before its suffix"),
    ):
        with pytest.raises(ValueError, match=f"out = '{re.escape(path)}' is not allowed: {message}"):
            check_video_path("out", path)
    assert check_video_path("out", "frames/.gif/") == "png"  # a folder of that name, asked for as one
