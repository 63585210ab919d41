"""Reading numpy files that users give: what a damaged one raises, and one array, never unpickled."""

import math
import os
import tokenize
import zipfile
import zlib

import numpy as np

from ..sim.checks import fail

#: The errors of ``np.load`` on a truncated or damaged ``.npy``/``.npz``: besides I/O and format
#: errors, a damaged header fails numpy's parser (``ast.literal_eval``) with a SyntaxError or a
#: TokenError, and a damaged archive member with zipfile's or zlib's errors.
DAMAGED_FILE_ERRORS = (
    OSError,
    EOFError,
    ValueError,
    KeyError,
    SyntaxError,
    tokenize.TokenError,
    zipfile.BadZipFile,
    zlib.error,
)


def load_npy(path: str | os.PathLike, name: str) -> np.ndarray:
    """The array of the ``.npy`` file ``path``; a ValueError names the file as ``name`` and says why not."""
    try:
        with open(path, "rb") as handle:
            magic = handle.read(6)
    except FileNotFoundError:
        raise fail(name, str(path), "no such file") from None
    except OSError as error:
        raise fail(name, str(path), f"cannot be read ({error.strerror or error})") from None
    if magic[:4] == b"PK\x03\x04":
        raise fail(name, str(path), "expected an .npy file holding one array, not an .npz archive")
    if magic != b"\x93NUMPY":  # numpy would take anything else for a pickle
        raise fail(name, str(path), "not a numpy .npy file (np.save writes one)")
    try:
        with open(path, "rb") as handle:  # the header first: a damaged one may claim more than memory holds
            check_header(handle, os.path.getsize(path))
        return np.load(path, allow_pickle=False)
    except DAMAGED_FILE_ERRORS as error:
        raise fail(name, str(path), f"cannot be read as a numpy .npy array ({error})") from None


def check_header(handle, size: int) -> None:
    """Read the ``.npy`` header at ``handle`` (of ``size`` bytes in all) and raise a ValueError if
    it is damaged: a negative side, or more bytes claimed than the file holds (which ``np.load``
    would try to allocate)."""
    version = np.lib.format.read_magic(handle)
    header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    shape, _, dtype = header(handle)
    data_bytes = size - handle.tell()
    if any(side < 0 for side in shape):
        raise ValueError(f"its header's shape {shape} has a negative side")
    claimed = math.prod(shape) * dtype.itemsize
    if claimed > data_bytes and not dtype.hasobject:  # (an object array is refused as a pickle)
        raise ValueError(
            f"truncated: its header says {dtype} of shape {shape}, {claimed} bytes, and it holds {data_bytes}"
        )


def load_npz(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every member of the ``.npz`` archive ``path``, never unpickled; each array's header is checked
    (:func:`check_header`) before numpy allocates what it claims. A damaged archive raises one of
    :data:`DAMAGED_FILE_ERRORS`."""
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            if info.filename.endswith(".npy"):
                with archive.open(info) as member:
                    try:
                        check_header(member, info.file_size)
                    except ValueError as error:
                        raise ValueError(f"{info.filename}: {error}") from None
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}
