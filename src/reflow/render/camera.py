"""The orbit camera of 3D pictures: where ``shaders/include/volume.glsl`` casts its rays from.

The camera circles a target (the grid's centre unless told) on a sphere: ``azimuth`` turns it
about the vertical y axis, ``elevation`` raises it above the horizontal plane, ``zoom`` brings it
closer. At azimuth 0 and elevation 0 it looks at the grid's front face (the z = depth face)
along -z, with x to the right and y up; azimuth 90 looks from the +x side, 180 from behind (x
to the left), and elevation 90 from above. Grid coordinates as everywhere in reflow: cell
``(i, j, k)`` spans ``[i, i+1] x [j, j+1] x [k, k+1]``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..sim.checks import in_range, vector

MAX_ELEVATION = 89.0  # degrees: straight above or below, the camera's up direction is undefined
SMALLEST_ZOOM = 1e-3  # the grid a thousandth of the picture: nothing to see, and no overflow of the eye's distance
MAX_ZOOM = 100.0


@dataclasses.dataclass(frozen=True)
class Camera:
    """An orbit camera (angles in degrees); :meth:`replace` gives a changed copy.

    - ``azimuth``: about the y axis, any angle in [-360, 360] (0: from the front, +z);
    - ``elevation``: above the horizontal, in [-89, 89];
    - ``zoom``: in [0.001, 100]; 1 frames the whole grid, 2 shows it twice as large;
    - ``target``: the point looked at, ``(x, y, z)`` in grid coordinates, or None for the grid's centre;
    - ``field_of_view``: the vertical opening angle, in [1, 120].
    """

    azimuth: float = 30.0
    elevation: float = 20.0
    zoom: float = 1.0
    target: tuple[float, float, float] | None = None
    field_of_view: float = 40.0

    def __post_init__(self):
        checked = {
            "azimuth": in_range("azimuth", self.azimuth, -360.0, 360.0),
            "elevation": in_range("elevation", self.elevation, -MAX_ELEVATION, MAX_ELEVATION),
            "zoom": in_range("zoom", self.zoom, SMALLEST_ZOOM, MAX_ZOOM),
            "target": None if self.target is None else vector("target", self.target, 3, -1e6, 1e6),
            "field_of_view": in_range("field_of_view", self.field_of_view, 1.0, 120.0),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    def replace(self, **changes) -> Camera:
        return dataclasses.replace(self, **changes)

    def uniforms(self, grid_size: tuple[int, int, int], aspect: float) -> dict[str, tuple[float, float, float]]:
        """The camera's uniforms of ``include/volume.glsl`` for a picture ``aspect`` = width / height:
        the eye and the vectors from it to the picture's centre, right edge and top edge."""
        a, e = math.radians(self.azimuth), math.radians(self.elevation)
        towards_eye = np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])
        target = np.asarray(grid_size, np.float64) / 2.0 if self.target is None else np.asarray(self.target)
        # far enough that the grid's bounding sphere fits the narrower of the two opening angles
        half_height = math.tan(math.radians(self.field_of_view) / 2.0)
        half_narrower = math.atan(half_height * min(aspect, 1.0))
        radius = 0.5 * math.dist((0, 0, 0), grid_size)
        eye = target + towards_eye * radius / math.sin(half_narrower) / self.zoom
        forward = -towards_eye
        right = np.cross(forward, (0.0, 1.0, 0.0))
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        as_tuple = lambda v: tuple(float(c) for c in v)
        return {
            "camera_eye": as_tuple(eye),
            "camera_forward": as_tuple(forward),
            "camera_right": as_tuple(right * half_height * aspect),
            "camera_up": as_tuple(up * half_height),
        }
