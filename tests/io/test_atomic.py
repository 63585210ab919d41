"""Atomic writes: the target is replaced whole or not at all."""

import os
from pathlib import Path

import pytest

from reflow.io import atomic
from reflow.io.atomic import NAME_MAX, atomic_path, atomic_write, check_output_file


def test_a_written_file_replaces_the_target_with_the_usual_mode(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    with atomic_path(target) as temporary:
        assert temporary.parent == tmp_path and temporary.suffix == ".bin"
        temporary.write_bytes(b"new")
    assert target.read_bytes() == b"new"
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["data.bin"]


def test_a_failed_write_keeps_the_target_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError), atomic_path(target) as temporary:
        temporary.write_bytes(b"half")
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["data.bin"]


def test_a_temporary_that_cannot_be_removed_leaves_the_writes_own_error(tmp_path, monkeypatch):
    """Where the folder was made read-only during the write, the error said is the write's, not the
    removal's of the hidden temporary."""
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")

    def refused(path, missing_ok=False):
        raise PermissionError(13, "Permission denied", str(path))

    with pytest.raises(RuntimeError, match="disk full"), atomic_path(target) as temporary:
        temporary.write_bytes(b"half")
        monkeypatch.setattr(Path, "unlink", refused)
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"old"


def test_an_interrupt_while_the_temporary_is_made_leaves_nothing(tmp_path, monkeypatch):
    def interrupted(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(atomic.os, "chmod", interrupted)
    opened = len(os.listdir("/proc/self/fd"))
    with pytest.raises(KeyboardInterrupt), atomic_write(tmp_path / "data.bin"):
        pass
    assert list(tmp_path.iterdir()) == [] and len(os.listdir("/proc/self/fd")) == opened


def test_atomic_write_gives_a_file_object(tmp_path):
    target = tmp_path / "data.bin"
    target.write_bytes(b"old")
    with atomic_write(target) as file:
        file.write(b"new")
    assert target.read_bytes() == b"new"
    with pytest.raises(RuntimeError), atomic_write(target) as file:
        file.write(b"half")
        raise RuntimeError("disk full")
    assert target.read_bytes() == b"new"
    assert [p.name for p in tmp_path.iterdir()] == ["data.bin"]


def test_a_folder_is_refused_and_left_alone(tmp_path):
    (tmp_path / "kept.txt").write_text("kept")
    for writer in (atomic_write, atomic_path):
        with pytest.raises(IsADirectoryError, match="where a file is to be written"), writer(tmp_path):
            pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept.txt"]
    assert sorted(p.name for p in tmp_path.parent.iterdir() if p.name.startswith(f".{tmp_path.name}-")) == []


def test_a_link_keeps_pointing_at_the_file_written_which_keeps_its_mode(tmp_path):
    target = tmp_path / "target.png"
    target.write_bytes(b"old")
    target.chmod(0o600)
    link = tmp_path / "link.png"
    link.symlink_to(target)
    with atomic_write(link) as file:
        file.write(b"new")
    assert link.is_symlink() and target.read_bytes() == b"new"
    assert target.stat().st_mode & 0o777 == 0o600


def test_a_pipe_is_not_replaced_and_a_long_name_is_written_or_refused(tmp_path):
    pipe = tmp_path / "pipe.csv"
    os.mkfifo(pipe)
    with pytest.raises(OSError, match="Not a regular file"), atomic_write(pipe):
        pass
    with pytest.raises(ValueError, match=r"out = '.*pipe.csv' is not allowed: it is not a regular file"):
        check_output_file("out", pipe)
    assert pipe.is_fifo()
    with pytest.raises(OSError, match="File name too long"), atomic_path(tmp_path / ("a." + "x" * 250)):
        pass  # a suffix too long for any temporary: refused, not cut for ever
    longest = tmp_path / ("n" * (NAME_MAX - 4) + ".png")  # its temporary's name is cut short
    with atomic_write(longest) as file:
        file.write(b"png")
    assert longest.read_bytes() == b"png"
    for too_long in (tmp_path / ("n" * NAME_MAX + ".png"), tmp_path / ("n" * 300) / "x.png"):
        with pytest.raises(ValueError, match=f"is not allowed: a name in it is longer than {NAME_MAX} bytes"):
            check_output_file("out", too_long, ".png")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["pipe.csv", longest.name])
