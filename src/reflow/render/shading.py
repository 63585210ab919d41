"""The uniforms of the picture shaders: what to draw and how (``shaders/include/shade.glsl``),
which plane of a 3D grid (slices) and from where (``shaders/include/volume.glsl``).

:meth:`reflow.Simulation.render` and the viewer draw with the same values, checked here once.
"""

from __future__ import annotations

from ..sim import reference, storage
from ..sim.checks import choice, fail, in_range, integer, vector
from ..sim.params import FLOAT32_TINY, Params
from .camera import Camera
from .colormap import COLORMAP_NAMES

#: Indices of shade.glsl's MODE_* constants.
RENDER_MODES = ("colour", "density", "speed", "vorticity", "pressure")
#: The modes of the ray-marched 3D picture (vorticity has a direction: slices draw it).
VOLUME_MODES = ("colour", "density", "speed", "pressure")
SLICE_AXES = ("x", "y", "z")
DEFAULT_PICTURE = (512, 512)  # pixels of a 3D picture unless told
MAX_PICTURE_SIDE = 8192  # pixels
DEFAULT_OPACITY = 1.0  # the 3D picture's absorption per cell of fluid at the rest density
#: The colour map of each mode but "colour" (which draws the dye) unless one is given.
DEFAULT_COLORMAPS = {"density": "inferno", "speed": "inferno", "vorticity": "coolwarm", "pressure": "inferno"}


def default_scale(mode: str, params: Params) -> float:
    """The value at the top of the map unless told: twice the rest density (density),
    ``max_speed`` (speed), ``max_speed / 8``, a difference of ``max_speed`` over 8 cells
    (vorticity), and the pressure at twice the rest density (pressure)."""
    choice("mode", mode, tuple(DEFAULT_COLORMAPS))
    if mode == "density":
        return 2.0 * params.rest_density
    if mode == "speed":
        return params.max_speed
    if mode == "vorticity":
        return params.max_speed / 8.0
    pressure = float(reference.equation_of_state(2.0 * params.rest_density, params))
    return pressure if pressure > 0.0 else 1.0  # stiffness 0: every pressure is 0, any scale draws it


def shading_uniforms(
    params: Params, grid_size: tuple[int, ...], mode: str = "colour", *, colormap=None, scale=None
) -> dict[str, object]:
    """What ``shade.glsl`` needs to colour the cells of ``mode`` through ``colormap`` (default:
    :data:`DEFAULT_COLORMAPS`) with ``scale`` at its top (default: :func:`default_scale`)."""
    choice("mode", mode, RENDER_MODES)
    if mode == "colour":
        for name, value in (("colormap", colormap), ("scale", scale)):
            if value is not None:
                raise fail(name, value, "the 'colour' mode draws the dye and takes no colour map or scale")
        colormap_index, scale = 0, 1.0  # unused by the dye
    else:
        colormap = DEFAULT_COLORMAPS[mode] if colormap is None else choice("colormap", colormap, COLORMAP_NAMES)
        # from float32's smallest normal: a smaller one reaches the shader as 0
        scale = default_scale(mode, params) if scale is None else in_range("scale", scale, FLOAT32_TINY, 1e30)
        colormap_index = COLORMAP_NAMES.index(colormap)
    return {
        "grid_size": grid_size,
        "mode": RENDER_MODES.index(mode),
        "colormap_index": colormap_index,
        "scale": scale,
        "rest_density": params.rest_density,
        "lattice_density": params.lattice_density,
        "stiffness": params.stiffness,
        "exponent": params.exponent,
        "max_pressure": reference.max_pressure(params),
        "kernel_radius": params.kernel_radius,
        # the packed storage's, for programs of one's own
        "velocity_scale": storage.velocity_scale(params.stencil_radius, params.dt),
    }


def require_3d(grid_size: tuple[int, ...], name: str, value) -> None:
    if len(grid_size) != 3:
        raise fail(name, value, "slices and cameras are for 3D grids; a 2D grid is its own picture: use render()")


def slice_size(grid_size: tuple[int, ...], axis: str) -> tuple[int, int]:
    """(width, height) in pixels of the picture of the plane normal to ``axis``."""
    require_3d(grid_size, "axis", axis)
    w, h, d = grid_size
    return {"x": (d, h), "y": (w, d), "z": (w, h)}[choice("axis", axis, SLICE_AXES)]


def slice_uniforms(grid_size: tuple[int, ...], axis: str, index: int | None = None) -> dict[str, int]:
    """The plane of ``shade.glsl``'s slices: normal to ``axis`` through cell ``index`` of that axis
    (default: the middle one)."""
    require_3d(grid_size, "axis", axis)
    number = SLICE_AXES.index(choice("axis", axis, SLICE_AXES))
    cells = grid_size[number]
    index = cells // 2 if index is None else integer(f"index (of axis {axis})", index, 0, cells - 1)
    return {"slice_axis": number, "slice_index": index}


def picture_size(size) -> tuple[int, int]:
    """A 3D picture's (width, height) in pixels: :data:`DEFAULT_PICTURE` for None."""
    if size is None:
        return DEFAULT_PICTURE
    width, height = vector("size", size, 2, 1, MAX_PICTURE_SIDE)
    if width != int(width) or height != int(height):
        raise fail("size", size, "expected whole numbers of pixels (width, height)")
    return int(width), int(height)


def volume_uniforms(
    grid_size: tuple[int, ...], camera: Camera | None, aspect: float, background=None, opacity: float | None = None
) -> dict[str, object]:
    """What ``volume.glsl`` needs for a picture of ``aspect`` = width / height seen from ``camera``
    (default ``Camera()``) with ``background`` (RGB in [0, 1], default black) behind and
    ``opacity`` the absorption per cell at the rest density (default :data:`DEFAULT_OPACITY`)."""
    require_3d(grid_size, "camera", camera)
    camera = Camera() if camera is None else camera
    if not isinstance(camera, Camera):
        raise fail("camera", camera, "expected a reflow.render.Camera")
    return {
        **camera.uniforms(grid_size, aspect),
        "background": (0.0, 0.0, 0.0) if background is None else vector("background", background, 3, 0.0, 1.0),
        "opacity": DEFAULT_OPACITY if opacity is None else in_range("opacity", opacity, 0.0, 1e3, low_open=True),
    }
