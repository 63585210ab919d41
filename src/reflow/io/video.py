"""Frames to video (MP4 through imageio-ffmpeg, GIF through Pillow) or to a folder of PNGs.

Video files are written to a temporary file beside the target and renamed into
place only when complete: a failed or interrupted write never destroys the
previous file.
"""

from __future__ import annotations

import contextlib
import errno
import itertools
import os
import shutil
from pathlib import Path
from typing import Self

import imageio.v2 as imageio
import imageio_ffmpeg
import numpy as np
from PIL import Image
from PIL.PngImagePlugin import PngInfo

from ..sim.checks import fail, in_range, integer
from .atomic import atomic_path, atomic_write, unusable_name, unwritable_file, unwritable_folder
from .series import MAX_FRAME, frame_number, remove_later_frames, resumed

VIDEO_SUFFIXES = (".mp4", ".gif")
#: The longest side of a frame each kind of video holds: libx264's, and a GIF's 16-bit sides.
LARGEST_SIDE = {"mp4": 16384, "gif": 65535}
MP4_PIXEL_LIMIT = 2**31 // 8  # ffmpeg's bound on (width + 128) * (height + 128)
FULL_DISK = 1 << 20  # bytes free below which a video that could not be finished is put down to a full disk


def video_kind(name: str, path: str | os.PathLike) -> str:
    """What ``path`` asks for: "mp4", "gif", or "png" (a folder of frames: no suffix, or a trailing
    ``/``); any other suffix is refused, naming the field ``name``."""
    suffix = Path(path).suffix.lower()
    if str(path) == "-":
        raise fail(name, "-", "a video is not written to standard output: give a .mp4 or .gif file, or a folder")
    if Path(path).name.lower() in VIDEO_SUFFIXES and not str(path).endswith(("/", os.sep)):
        raise fail(name, str(path), f"give the {Path(path).name.lower()} file a name before its suffix")
    if str(path).endswith(("/", os.sep)) or suffix == "":
        return "png"
    if suffix in VIDEO_SUFFIXES:
        return suffix[1:]
    raise fail(name, str(path), "expected a .mp4 or .gif file, or a folder for PNG frames")


def check_video_path(name: str, path: str | os.PathLike) -> str:
    """:func:`video_kind` of ``path``, refusing an empty path, a video file's name that is a folder,
    and a path that cannot be written (:func:`~reflow.io.atomic.unwritable_folder`)."""
    if str(path) == "":
        raise fail(name, "", "give a .mp4 or .gif file, or a folder for PNG frames")
    kind = video_kind(name, path)
    if problem := unusable_name(Path(path)):
        raise fail(name, str(path), problem)
    if kind != "png" and Path(path).is_dir():
        raise fail(name, str(path), "it is a folder; give the video file's name, or end the path with / for PNG frames")
    if problem := unwritable_folder(Path(path)) if kind == "png" else unwritable_file(Path(path)):
        raise fail(name, str(path), problem)
    return kind


def upscale(frame: np.ndarray, scale: int) -> np.ndarray:
    """Nearest-neighbour enlargement by an integer factor."""
    if isinstance(scale, bool) or not isinstance(scale, (int, np.integer)) or scale < 1:
        raise fail("scale", scale, "expected an integer >= 1")
    if scale == 1:
        return frame
    return np.repeat(np.repeat(frame, scale, axis=0), scale, axis=1)


def frame_size(kind: str, width: int, height: int) -> tuple[int, int]:
    """The (width, height) of the frames a video of ``kind`` holds for pictures of ``width`` x ``height``."""
    return (width + width % 2, height + height % 2) if kind == "mp4" else (width, height)


def _even(frame: np.ndarray) -> np.ndarray:
    """H.264 in yuv420p needs even sides: repeat the last row/column where needed."""
    h, w = frame.shape[:2]
    width, height = frame_size("mp4", w, h)
    return np.pad(frame, ((0, height - h), (0, width - w), (0, 0)), mode="edge")


def check_frame_size(kind: str, name: str, path, width: int, height: int) -> None:
    """Refuse frames of ``width`` x ``height`` pixels that a video of ``kind`` cannot hold (ffmpeg
    would write nothing, Pillow fail when the GIF is written at the end); PNG frames take any size."""
    if kind == "png":
        return
    largest = LARGEST_SIDE[kind]
    if kind == "mp4" and (width + 128) * (height + 128) >= MP4_PIXEL_LIMIT:
        bound = f"sides of at most {largest} and (width + 128) x (height + 128) below {MP4_PIXEL_LIMIT}"
    elif max(width, height) > largest:
        bound = f"sides of at most {largest}"
    else:
        return
    what, instead = ("an MP4 (H.264)", "a .gif or a folder of PNGs") if kind == "mp4" else ("a GIF", "a folder of PNGs")
    raise fail(
        name,
        str(path),
        f"its frames are {width} x {height} pixels, and {what} frame has {bound}: draw smaller frames, or write {instead}",
    )


def resumed_video_path(path: str | os.PathLike, step: int) -> Path:
    """Where a run resumed at ``step`` writes its part of the video ``path`` (a video file cannot be
    continued, and the earlier part stays as it is): ``run-from-step-1000.mp4``."""
    path = Path(path)
    return path.with_name(f"{path.stem}-from-step-{step}{path.suffix}")


def letterbox(frame: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """``frame`` (H, W, 3) fitted into ``size = (width, height)`` with black bars, for a video whose
    frames must all have the first one's size."""
    width, height = size
    if frame.shape[1] == width and frame.shape[0] == height:
        return frame
    scale = min(width / frame.shape[1], height / frame.shape[0])
    w, h = max(1, round(frame.shape[1] * scale)), max(1, round(frame.shape[0] * scale))
    resized = np.asarray(Image.fromarray(frame).resize((w, h), Image.Resampling.BILINEAR))
    out = np.zeros((height, width, 3), np.uint8)
    y, x = (height - h) // 2, (width - w) // 2
    out[y : y + h, x : x + w] = resized
    return out


MAX_GIF_FPS = 50
LONGEST_GIF_FRAME_MS = 655_350  # a frame's time is 16 bits of hundredths of a second
MIN_GIF_FPS = 1000 / LONGEST_GIF_FRAME_MS


def gif_durations(repeats: list[bool], fps: float) -> list[int]:
    """Each frame's time in milliseconds, whole hundredths of a second (a GIF's unit) that keep the
    frames on the clock of ``fps``: at 30 fps 30, 40 and 30 ms (one time for all, 30 ms, plays 11 % fast).
    ``repeats[i]``: frame i shows what frame i − 1 does. A GIF shows a run of repeated frames as one
    frame, whose time is at most 655.35 s: a longer still is held that long."""
    ticks = [round(100 * i / fps) for i in range(len(repeats) + 1)]
    durations, still = [], 0
    for repeat, (earlier, later) in zip(repeats, itertools.pairwise(ticks)):
        duration = 10 * (later - earlier)
        if repeat:
            duration = min(duration, LONGEST_GIF_FRAME_MS - still)
        still = still + duration if repeat else duration
        durations.append(duration)
    return durations


def resumed_png(folder: Path, step: int, every: int) -> tuple[int, bool]:
    """How a run resumed at ``step``, with a PNG frame every ``every`` steps, continues the frames in
    ``folder`` (each frame's step is in its text): the number of its first frame, and whether the
    earlier ones stop short of ``step`` (:func:`reflow.io.series.resumed`)."""
    return resumed(_earlier_pngs(folder, step) if step else {}, step, every, step // every)


def _earlier_pngs(folder: Path, step: int) -> dict[int, int]:
    """The PNG frames in ``folder`` of ``step`` or an earlier one, as their text says: number -> step."""
    earlier = {}
    for path in folder.glob("frame_*.png"):
        number = frame_number(path.name, ".png")
        try:
            with Image.open(path) as picture:  # its text chunk comes before the pixels, which stay unread
                shown = int(picture.info.get("step", "-1"))
        except (OSError, ValueError, SyntaxError):  # a damaged frame is replaced
            continue
        if number >= 0 and 0 <= shown <= step:
            earlier[number] = shown
    return earlier


class FrameWriter:
    """Writes (H, W, 3) uint8 frames in image order to ``path``: ``.mp4``, ``.gif``, or a folder
    (a path with no suffix, or ending in ``/``) that receives ``frame_00000.png``, ... (each frame
    written atomically; the first replaces the folder's later frames, :func:`remove_later_frames`).

    Use as a context manager; the file appears when the block exits without error."""

    def __init__(self, path: str | os.PathLike, fps: float = 30.0, *, name: str = "out", first: int = 0):
        self.path = Path(path)
        self.fps = in_range("fps", fps, 0.0, 1000.0, low_open=True)
        self.frames = 0
        self.size: tuple[int, int] | None = None  # (width, height) of the frames as written (MP4: even sides)
        self.first = integer("first", first, 0, MAX_FRAME)  # the first PNG's number: a resumed run continues
        self.name = name  # the option or key that gave the path, for errors
        self.kind = check_video_path(name, path)
        if self.kind == "gif" and self.fps > MAX_GIF_FPS:
            raise fail(
                "fps",
                fps,
                f"a GIF's frame times are whole hundredths of a second, and shorter ones than 2 are slowed "
                f"down by viewers: at most {MAX_GIF_FPS} for a GIF",
            )
        if self.kind == "gif" and self.fps < MIN_GIF_FPS:
            raise fail(
                "fps",
                fps,
                f"a GIF holds a frame for at most {LONGEST_GIF_FRAME_MS / 1000:g} s: at least {MIN_GIF_FPS:.4g} for a GIF",
            )
        self._writer = None  # MP4: imageio's ffmpeg writer
        self._gif: list[Image.Image] = []  # GIF: Pillow writes the frames at the end, as one file,
        self._gif_repeats: list[bool] = []  # each frame in its 256 colours, and whether it repeats the last
        self._gif_shown = b""  # the last frame as it will show
        self._atomic: contextlib.AbstractContextManager | None = None

    def __enter__(self) -> Self:
        if self.kind == "png":  # the path was checked by check_video_path; the folder is made by the first frame
            return self
        self._atomic = atomic_path(self.path)
        self._temporary = self._atomic.__enter__()
        if self.kind == "mp4":
            self._writer = imageio.get_writer(
                self._temporary,
                format="FFMPEG",
                fps=self.fps,
                codec="libx264",
                quality=8,
                pixelformat="yuv420p",
                macro_block_size=1,
                ffmpeg_log_level="error",  # not libx264's notes on levels; a failure still says why
            )
        return self

    def append(self, frame: np.ndarray, step: int | None = None) -> None:
        """Add ``frame``; a PNG frame keeps ``step``, the simulation's step it shows, in its text
        (:func:`resumed_first_png`)."""
        frame = self._checked(frame)
        if self.kind == "png":
            text = PngInfo()
            if step is not None:
                text.add_text("step", str(int(step)))
            with atomic_write(self.path / f"frame_{self.first + self.frames:05d}.png") as file:
                Image.fromarray(frame).save(file, format="PNG", pnginfo=text)
            if self.frames == 0:
                remove_later_frames(self.path, ".png", self.first)
        elif self.kind == "mp4":
            frame = _even(frame)
            if self.frames == 0:
                check_frame_size("mp4", self.name, self.path, frame.shape[1], frame.shape[0])
            self._writer.append_data(frame)
        else:
            if self.frames == 0:
                check_frame_size("gif", self.name, self.path, frame.shape[1], frame.shape[0])
            # in the colours the GIF will hold, as Pillow would choose them, so that a repeat is what Pillow merges
            picture = Image.fromarray(frame).convert("P", palette=Image.Palette.ADAPTIVE)
            shown = picture.convert("RGB").tobytes()
            self._gif_repeats.append(bool(self._gif) and shown == self._gif_shown)
            self._gif.append(picture)
            self._gif_shown = shown
        self.size = self.size or (frame.shape[1], frame.shape[0])
        self.frames += 1

    def _checked(self, frame) -> np.ndarray:
        """``frame`` as an (H, W, 3) uint8 array the size of the first frame, or a ValueError."""
        frame = np.asarray(frame)
        if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3 or 0 in frame.shape:
            raise fail("frame", f"an array of {frame.dtype} and shape {frame.shape}", "expected (H, W, 3) uint8")
        if self.frames and frame.shape[:2] != self._first_shape:
            raise fail(
                "frame",
                f"{frame.shape[1]} x {frame.shape[0]} pixels",
                f"every frame is {self._first_shape[1]} x {self._first_shape[0]} pixels, as the first was",
            )
        self._first_shape = frame.shape[:2]
        return frame

    def __exit__(self, kind, error, traceback) -> None:
        if self._atomic is None:
            return
        try:
            if self._writer is not None:
                self._writer.close()
            if kind is None and self.kind == "gif" and self._gif:
                first, *rest = self._gif
                first.save(
                    self._temporary,
                    format="GIF",
                    save_all=True,
                    append_images=rest,
                    duration=gif_durations(self._gif_repeats, self.fps),
                    loop=0,
                )
            if kind is None and self.kind == "mp4" and self.frames:
                self._check_complete()
        except BaseException as failure:
            self._atomic.__exit__(type(failure), failure, failure.__traceback__)
            raise
        if kind is None and self.frames == 0:  # nothing to show: the previous file stays
            kind, error = RuntimeError, RuntimeError("no frames were written")
        self._atomic.__exit__(kind, error, traceback)

    def _check_complete(self) -> None:
        """ffmpeg reports a failure to finish the file (a full disk) only on its stderr: read the
        video's index back, and refuse a file without one or shorter than its frames (ffmpeg
        gives the duration in hundredths of a second)."""
        try:
            frames = imageio_ffmpeg.read_frames(self._temporary)
            meta = next(frames)
            frames.close()
            complete = meta["duration"] >= (self.frames - 1) / self.fps - 0.01
        except (OSError, RuntimeError, KeyError, TypeError, StopIteration):
            complete = False
        if not complete:
            full = shutil.disk_usage(self._temporary.parent).free < FULL_DISK
            reason = (
                "no space is left on its device"
                if full
                else "ffmpeg's messages above say why, if it printed any: a file-size limit or a killed encoder prints none"
            )
            raise OSError(errno.EIO, f"the encoder could not finish the video ({reason})", str(self.path))
