"""Reading a GPU buffer back without mapping it.

NVIDIA's driver moves a buffer that the CPU maps for reading into system memory, and the passes
then reach it across PCIe: a 3D step at 256³ took 140 ms instead of 5 once its state had been
read back (BENCHMARKS.md). So the state buffers are never mapped: a read copies the bytes into a
staging buffer on the GPU and maps that one. (The ledger, which the emit pass adds to, too; the
buffers that only the host reads, the reduce pass's partial sums and a picture's pixels, are read
directly: no pass reads them.)
"""

from __future__ import annotations

import moderngl


def read_buffer(
    ctx: moderngl.Context,
    buffer: moderngl.Buffer,
    size: int = -1,
    offset: int = 0,
    staging: moderngl.Buffer | None = None,
) -> bytes:
    """``size`` bytes of ``buffer`` from ``offset`` (all after it for -1), through a staging copy:
    ``staging`` if given (kept, for reads that repeat), else a buffer made for this read."""
    size = buffer.size - offset if size < 0 else size
    if size == 0:
        return b""
    own = staging is None
    if own:
        staging = ctx.buffer(reserve=size)
    elif staging.size < size:
        raise ValueError(f"staging buffer of {staging.size} bytes is not allowed: the read needs {size}")
    try:
        ctx.copy_buffer(staging, buffer, size, read_offset=offset)
        return staging.read(size)
    finally:
        if own:
            staging.release()
