"""Reading buffers back through a staging copy."""

import numpy as np
import pytest

from reflow.gpu import get_context, read_buffer


@pytest.mark.parametrize("size,offset", [(-1, 0), (-1, 12), (40, 8), (0, 16)])
def test_read_buffer_returns_the_bytes_asked_for(size, offset):
    ctx = get_context()
    data = np.arange(64, dtype=np.uint8).tobytes()
    buffer = ctx.buffer(data)
    try:
        expected = data[offset:] if size < 0 else data[offset : offset + size]
        assert read_buffer(ctx, buffer, size, offset) == expected
    finally:
        buffer.release()


def test_read_buffer_reuses_a_staging_buffer_and_refuses_a_small_one():
    ctx = get_context()
    data = np.arange(64, dtype=np.uint8).tobytes()
    buffer, staging, small = ctx.buffer(data), ctx.buffer(reserve=32), ctx.buffer(reserve=8)
    try:
        assert read_buffer(ctx, buffer, 32, 0, staging) == data[:32]
        assert read_buffer(ctx, buffer, 16, 40, staging) == data[40:56]
        with pytest.raises(ValueError, match="staging buffer of 8 bytes is not allowed: the read needs 16"):
            read_buffer(ctx, buffer, 16, 0, small)
    finally:
        for b in (buffer, staging, small):
            b.release()
