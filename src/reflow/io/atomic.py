"""Writing a file so that a failure never destroys the previous one: write a temporary
file beside the target, fsync it, and rename it into place (``os.replace`` is atomic
within a folder)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def temporary_beside(path: Path) -> Path:
    """A new empty hidden file in ``path``'s folder, with ``path``'s suffix (writers that
    add the suffix themselves find it there)."""
    handle, name = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(handle)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(name, 0o666 & ~umask)  # mkstemp's file is private; the result gets a new file's usual mode
    return Path(name)


def commit(temporary: Path, path: Path) -> None:
    """Flush ``temporary`` to disk and rename it onto ``path``."""
    with open(temporary, "rb") as written:
        os.fsync(written.fileno())
    os.replace(temporary, path)


@contextmanager
def replacing(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path to write; it replaces ``path`` when the block succeeds and is
    removed when it fails."""
    path = Path(path)
    temporary = temporary_beside(path)
    try:
        yield temporary
        commit(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
