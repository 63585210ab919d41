"""``reflow info``: the GPU reflow runs on and what fits on it."""

from __future__ import annotations


def register(commands) -> None:
    parser = commands.add_parser(
        "info",
        help="print the GPU, OpenGL version and the largest grid that fits",
        description="Print the OpenGL renderer reflow uses and what fits on it.",
    )
    parser.set_defaults(run=run)


def run(args) -> int:
    from ..sim.capacity import device_info

    info = device_info()
    width, height = info["largest_grid"]
    print(f"renderer        {info['renderer']}")
    print(f"vendor          {info['vendor']}")
    print(f"OpenGL          {info['version']}")
    print(f"software        {'yes' if info['software'] else 'no'}")
    print(f"memory          {info['memory_bytes'] / 2**30:.1f} GiB ({info['memory_source']})")
    print(f"storage buffer  {info['max_storage_block_bytes'] / 2**20:.0f} MiB at most")
    print(
        f"largest grid    {width} x {height} ({info['largest_cells']:,} cells at {info['bytes_per_cell']} bytes a cell)"
    )
    edge = info["largest_volume"][0]
    print(
        f"largest volume  {edge} x {edge} x {edge} ({info['largest_voxels']:,} voxels at {info['bytes_per_voxel']} "
        "bytes a voxel, packed storage)"
    )
    return 0
