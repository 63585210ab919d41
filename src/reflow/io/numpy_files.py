"""What reading a damaged numpy file raises."""

import tokenize
import zipfile
import zlib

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
