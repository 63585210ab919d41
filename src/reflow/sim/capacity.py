"""What a device holds: the largest grids that fit it."""

from __future__ import annotations

import moderngl

from ..gpu.context import gpu_info
from .params import Params
from .simulation import Simulation
from .storage import motion_bytes


def device_info(ctx: moderngl.Context | None = None) -> dict:
    """:func:`~reflow.gpu.context.gpu_info`, and the largest square grid and cube of voxels that fit
    with the default parameters (the packed storage in 3D): limited by the largest single buffer
    and by the memory."""
    info = gpu_info(ctx)
    memory, max_block = info["memory_bytes"], info["max_storage_block_bytes"]

    def largest(params: Params) -> tuple[int, int]:
        """(cells, bytes a cell)."""
        per_cell = Simulation.memory_bytes_per_cell(params)
        cells = max_block // motion_bytes(params.storage, params.dim)
        return (min(cells, memory // per_cell) if memory else cells), per_cell

    cells, bytes_per_cell = largest(Params())
    voxels, bytes_per_voxel = largest(Params(dim=3, storage="packed"))
    side, edge = int(cells**0.5), round(voxels ** (1 / 3))
    edge -= edge**3 > voxels
    return {
        **info,
        "bytes_per_cell": bytes_per_cell,
        "largest_grid": (side, side),
        "largest_cells": int(cells),
        "bytes_per_voxel": bytes_per_voxel,
        "largest_volume": (edge, edge, edge),
        "largest_voxels": int(voxels),
    }
