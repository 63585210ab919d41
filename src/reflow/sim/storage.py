"""The host's twin of shaders/include/layout.glsl: how a cell's state is laid out in GPU
buffers, packed from and unpacked to float arrays.

Both layouts present the state as two (H, W, 4) float arrays: ``motion`` (offset x, y,
velocity x, y) and ``matter`` (mass, colour r, g, b).
"""

from __future__ import annotations

import numpy as np

SOLID_FLAG = np.uint32(1 << 30)


def state_bytes(storage: str) -> int:
    """Bytes of one copy of a cell's state."""
    return 16 if storage == "packed" else 32


def obstacle_bytes(storage: str) -> int:
    """Bytes a cell of the obstacle flags, where they are not inside the state."""
    return 0 if storage == "packed" else 4


def velocity_scale(stencil_radius: int, dt: float) -> float:
    """The packed layout's velocity range: no clamped velocity component exceeds ``R / dt``."""
    return stencil_radius / dt


def _unorm(values, bits):
    top = (1 << bits) - 1
    return np.round(np.clip(values, 0.0, 1.0) * top).astype(np.uint32)


def _snorm16(values):
    return (np.round(np.clip(values, -1.0, 1.0) * 32767.0).astype(np.int32) & 0xFFFF).astype(np.uint32)


def pack(motion: np.ndarray, matter: np.ndarray, solid: np.ndarray, scale: float) -> np.ndarray:
    """(H, W, 4) uint32 words of the packed layout."""
    offset = _unorm(motion[..., 0:2].astype(np.float64) + 0.5, 16)
    velocity = _snorm16(motion[..., 2:4].astype(np.float64) / scale)
    colour = _unorm(matter[..., 1:4].astype(np.float64), 10)
    words = np.empty(motion.shape[:-1] + (4,), np.uint32)
    words[..., 0] = offset[..., 0] | (offset[..., 1] << 16)
    words[..., 1] = velocity[..., 0] | (velocity[..., 1] << 16)
    words[..., 2] = matter[..., 0].astype(np.float32).view(np.uint32)
    words[..., 3] = colour[..., 0] | (colour[..., 1] << 10) | (colour[..., 2] << 20) | np.where(solid, SOLID_FLAG, 0)
    return words


def unpack(words: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """(motion, matter) float32 arrays of packed words, as the shaders decode them."""
    low, high = words & 0xFFFF, words >> 16
    motion = np.empty(words.shape, np.float32)
    motion[..., 0] = low[..., 0] / 65535.0 - 0.5
    motion[..., 1] = high[..., 0] / 65535.0 - 0.5
    signed = lambda q: np.maximum(q.astype(np.int16).astype(np.float64) / 32767.0, -1.0)
    motion[..., 2] = signed(low[..., 1]) * scale
    motion[..., 3] = signed(high[..., 1]) * scale
    matter = np.empty(words.shape, np.float32)
    matter[..., 0] = words[..., 2].view(np.float32)
    for channel in range(3):
        matter[..., 1 + channel] = ((words[..., 3] >> (10 * channel)) & 1023) / 1023.0
    return motion, matter
