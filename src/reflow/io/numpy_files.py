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
    damaged = "cannot be read as a numpy .npy array ({})"
    try:
        with open(path, "rb") as handle:  # the header first: a damaged one may claim more than memory holds
            version = np.lib.format.read_magic(handle)
            header = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, _, dtype = header(handle)
            data_bytes = os.path.getsize(path) - handle.tell()
    except DAMAGED_FILE_ERRORS as error:
        raise fail(name, str(path), damaged.format(error)) from None
    if any(side < 0 for side in shape):
        raise fail(name, str(path), damaged.format(f"its header's shape {shape} has a negative side"))
    claimed = math.prod(shape) * dtype.itemsize
    if claimed > data_bytes and not dtype.hasobject:  # (an object array is refused as a pickle below)
        raise fail(
            name,
            str(path),
            f"truncated: its header says {dtype} of shape {shape}, {claimed} bytes, and it holds {data_bytes}",
        )
    try:
        return np.load(path, allow_pickle=False)
    except DAMAGED_FILE_ERRORS as error:
        raise fail(name, str(path), damaged.format(error)) from None
