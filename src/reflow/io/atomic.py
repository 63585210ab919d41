"""Atomic file writes: a temporary file in the target's folder, fsync, then ``os.replace``,
so a failed or interrupted write never destroys the previous file."""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO


def os_error_text(error: OSError) -> str:
    """An OSError in one line, as the commands say it: what went wrong and the file it happened to."""
    where = f": {error.filename}" if error.filename else ""
    return f"{error.strerror or error}{where}"


def checked_path(name: str, path) -> Path:
    """``path`` as a Path, refused, naming ``name``, where it is no path (an int would be opened as
    a file descriptor) or an empty one."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"{name} = {path!r} is not allowed: expected a path (a str or os.PathLike)")
    if not os.fspath(path):
        raise ValueError(f"{name} = '' is not allowed: give a path")
    return Path(path)


NAME_MAX = 255  # bytes in a file's name on Linux and macOS (Windows counts 255 UTF-16 units)
_RANDOM_PART = 8 + 1  # tempfile's random characters, and the "-" before them


def target_of(path: Path) -> Path:
    """The file a write of ``path`` replaces: the end of a symbolic link, which stays a link."""
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def shortened(text: str, most: int = 40) -> str:
    """``repr(text)``, cut after ``most`` characters (a name too long to print whole)."""
    return repr(text) if len(text) <= most else f"{text[:most]!r}..."


def unusable_name(path: Path) -> str | None:
    """Why ``path`` cannot be a file's or folder's path, or None: a NUL character in it, or a name
    in it too long (ask first: Python 3.11's ``Path.exists()`` raises for either)."""
    if "\0" in str(path):
        return "it holds a NUL character, which no file name can"
    long = next((part for part in path.parts if len(os.fsencode(part)) > NAME_MAX), None)
    return None if long is None else f"a name in it is longer than {NAME_MAX} bytes ({long[:24]}...)"


def temporary_beside(path: Path, suffix: str = ".partial") -> tuple[int, Path]:
    """Create a hidden temporary file in the folder of the file that ``path`` names (the same file
    system, so the rename is atomic), with that file's mode if it exists; returns its open
    descriptor and its path."""
    if problem := unusable_name(path):
        raise OSError(errno.EINVAL, f"Invalid file name: {problem}", str(path))
    path = target_of(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, "Is a directory (where a file is to be written)", str(path))
    if path.exists() and not path.is_file():
        raise OSError(
            errno.EINVAL, "Not a regular file (a device, pipe or socket, which a write would replace)", str(path)
        )
    in_the_way = next((parent for parent in path.parents if parent.exists() and not parent.is_dir()), None)
    if in_the_way is not None:  # mkdir would say "File exists" of the file being written
        raise OSError(errno.ENOTDIR, "Not a directory (a file is in the way of the folder)", str(in_the_way))
    if problem := _dangling_link(path.parent):
        raise OSError(errno.ENOENT, f"No such folder: {problem}", str(path))
    prefix = f".{path.name}"
    while len(os.fsencode(prefix + suffix)) > NAME_MAX - _RANDOM_PART and len(prefix) > 1:  # cut a long name's
        prefix = prefix[:-1]
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, name = tempfile.mkstemp(prefix=f"{prefix}-", suffix=suffix, dir=path.parent)
    except OSError as error:  # named as the file it would have written, not its temporary
        raise OSError(error.errno, error.strerror, str(path)) from None
    try:  # mkstemp makes it private: give it the mode of the file it replaces, or the mode open() would
        os.chmod(name, stat.S_IMODE(path.stat().st_mode) if path.exists() else 0o666 & ~_umask())
    except BaseException:  # a failure or a Ctrl-C here leaves neither the file nor its descriptor
        os.close(handle)
        discard(Path(name))
        raise
    return handle, Path(name)


def discard(temporary: Path) -> None:
    """Remove ``temporary`` if it is there; where it cannot be (a folder made read-only), it stays,
    hidden, and the error that ended the write is the one raised, not this one."""
    try:
        temporary.unlink(missing_ok=True)
    except OSError:
        pass


def _dangling_link(folder: Path) -> str | None:
    """Where ``folder`` or one on its way is a symbolic link to nothing (mkdir would say "File
    exists" of it), what to do, or None."""
    dangling = next((p for p in (folder, *folder.parents) if p.is_symlink() and not p.exists()), None)
    if dangling is None:
        return None
    return f"{str(dangling)!r} is a link to nothing ({os.readlink(dangling)!r}): make what it names, or remove it"


def unwritable_file(path: Path, what: str = "file") -> str | None:
    """Why a file (``what``, in the message) could not be written at ``path`` by replacing it, or
    None: a folder there, a device or pipe there (replacing it would not write it), a name too
    long, or a folder on its way that cannot be (:func:`unwritable_folder`)."""
    if problem := unusable_name(path):
        return problem
    target = target_of(path)
    if target.is_dir():
        return f"it is a folder; give the {what}'s name"
    if target.exists() and not target.is_file():
        return "it is not a regular file (a device, pipe or socket), which a write would replace"
    return unwritable_folder(target.parent)


def unwritable_folder(folder: Path) -> str | None:
    """Why no file could be made in ``folder`` (made as needed, with the folders on its way), or
    None: a name too long, a file in the way, or a first existing folder on the way that takes no
    new file (found by making one there, and removing it at once). Nothing is left behind."""
    if problem := unusable_name(folder):
        return problem
    if problem := _dangling_link(folder):
        return problem
    existing = next((p for p in (folder, *folder.parents) if p.exists()), None)
    if existing is None:
        return None
    if not existing.is_dir():
        return f"a file is in the way: {str(existing)!r}"
    try:
        with tempfile.TemporaryFile(dir=existing):
            return None
    except OSError as error:
        return f"{str(existing)!r} cannot be written ({error.strerror or error})"


def check_output_file(name: str, path: str | os.PathLike, suffix: str | None = None, what: str = "file") -> None:
    """Refuse, naming the option or key ``name``, an output file that could not be written (its
    folders are made as needed): a suffix other than ``suffix``, a folder, a file in the way of its
    folder or a folder that takes no new file."""
    target = Path(path)
    if suffix and target.suffix.lower() != suffix:
        raise ValueError(f"{name} = {str(path)!r} is not allowed: expected a {suffix} file")
    if problem := unwritable_file(target, what):
        raise ValueError(f"{name} = {str(path)!r} is not allowed: {problem}")


def _umask() -> int:
    mask = os.umask(0)  # the only way to read it is to set it
    os.umask(mask)
    return mask


def commit(file: IO, temporary: Path, path: Path) -> None:
    """Flush ``file`` (open on ``temporary``) to disk, close it and rename it over ``path``."""
    file.flush()
    os.fsync(file.fileno())
    file.close()
    os.replace(temporary, target_of(path))


@contextmanager
def named_as(path: Path, temporary: Path) -> Iterator[None]:
    """An OSError in the block names ``path``, the file being written, not its temporary or nothing."""
    try:
        yield
    except OSError as error:
        if error.filename not in (None, str(temporary), temporary) or error.errno is None:
            raise
        raise OSError(error.errno, error.strerror, str(path)) from None


@contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "wb") -> Iterator[IO]:
    """A file that replaces ``path`` only when the block exits without error."""
    path = Path(path)
    handle, temporary = temporary_beside(path)
    try:
        with named_as(path, temporary), os.fdopen(handle, mode) as file:
            yield file
            commit(file, temporary, path)
    finally:
        discard(temporary)  # gone already once committed


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path``, with its suffix, for writers that open the file themselves
    (imageio picks the container by suffix); it replaces ``path`` only when the block exits without error."""
    path = Path(path)
    handle, temporary = temporary_beside(path, suffix=path.suffix)
    os.close(handle)
    try:
        with named_as(path, temporary):
            yield temporary
            with open(temporary, "rb+") as file:
                commit(file, temporary, path)
    finally:
        discard(temporary)
