"""The viewer's input mapping: pure functions from events and state to actions.

Nothing here opens a window or imports GLFW, so all of it is testable headless. Key
codes, mouse buttons, actions and modifier bits have GLFW's values (``glfw.KEY_ESCAPE``
is 256, ...). Coordinates:

- *window* coordinates are GLFW's cursor positions: origin at the top left, y down, in
  screen units, which on a HiDPI screen are larger than pixels;
- *framebuffer* coordinates are pixels, origin at the bottom left, y up (OpenGL's);
- *grid* coordinates are cells, origin at the grid's bottom left, y up: cell ``(i, j)``
  spans ``[i, i+1] x [j, j+1]``, as everywhere in reflow.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..render.camera import MAX_ELEVATION, MAX_ZOOM, Camera
from ..render.shading import SLICE_AXES

# GLFW's values.
RELEASE, PRESS, REPEAT = 0, 1, 2
MOUSE_LEFT, MOUSE_RIGHT, MOUSE_MIDDLE = 0, 1, 2
MOD_SHIFT, MOD_CONTROL = 0x1, 0x2
KEY_ESCAPE, KEY_TAB = 256, 258
KEY_LEFT_SHIFT, KEY_RIGHT_SHIFT = 340, 344

#: What a typed character does. Characters, not keys, so that ``+`` and ``.`` work on any
#: keyboard layout; letters in either case.
CHAR_COMMANDS = {
    " ": "pause",
    ".": "step",
    "r": "reset",
    "s": "screenshot",
    "v": "view",
    "c": "checkpoints",
    "+": "faster",
    "=": "faster",  # the + key without Shift on US layouts
    "-": "slower",
    "h": "help",
    "x": "slice",
    "a": "slice axis",
    "[": "slice back",
    "]": "slice forward",
}
#: Keys that type no character.
KEY_COMMANDS = {KEY_ESCAPE: "quit", KEY_TAB: "panel"}

#: The key list the help overlay and the README show.
KEY_HELP = (
    ("Space", "pause / resume"),
    (".", "one step (while paused)"),
    ("R", "reset: rebuild the scene (the panel's parameters are kept, its sources are the scene's)"),
    ("S", "screenshot (PNG)"),
    ("V", "next view mode"),
    ("C", "periodic checkpoints on / off"),
    ("+ / -", "more / fewer steps per frame"),
    ("Tab", "show / hide the panel"),
    ("H", "this key list"),
    ("Esc", "quit"),
    ("X", "3D: slice view on / off"),
    ("A", "3D: the slice's axis (x, y, z)"),
    ("[ / ]", "3D: move the slice back / forward"),
)
MOUSE_HELP = (
    ("left drag", "push the fluid along the drag"),
    ("Shift + left drag", "paint fluid of the panel's colour"),
    ("right drag", "draw obstacles"),
    ("Shift + right drag", "erase obstacles"),
    ("scroll", "brush size"),
    ("drop an image", "it becomes fluid (with Shift held: obstacles)"),
    ("3D: left drag", "orbit the camera"),
    ("3D: scroll", "zoom (in slice view: move the slice)"),
)

#: Steps per frame that + and - move between.
STEP_LADDER = (1, 2, 3, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128)
MIN_BRUSH_RADIUS = 1.0
SCROLL_FACTOR = 1.15  # brush radius change per scroll notch
ORBIT_DEGREES = 0.4  # camera turn per screen unit of a drag
ZOOM_FACTOR = 1.1  # camera zoom change per scroll notch
MIN_ZOOM = 0.2


def command_for_char(codepoint: int) -> str | None:
    """The command of a typed character (GLFW's char callback), or None."""
    return CHAR_COMMANDS.get(chr(codepoint).lower())


def command_for_key(key: int, action: int) -> str | None:
    """The command of a key that types no character (GLFW's key callback), on press only."""
    return KEY_COMMANDS.get(key) if action == PRESS else None


def shift_held(held: bool, key: int, action: int) -> bool:
    """Whether Shift is held after this key event (GLFW's drop events carry no modifiers)."""
    if key in (KEY_LEFT_SHIFT, KEY_RIGHT_SHIFT):
        return action != RELEASE
    return held


def tool_for_button(button: int, mods: int) -> str | None:
    """What a mouse drag does: ``"push"`` (left), ``"paint"`` (Shift + left), ``"obstacle"``
    (right), ``"erase"`` (Shift + right), or None."""
    shift = bool(mods & MOD_SHIFT)
    if button == MOUSE_LEFT:
        return "paint" if shift else "push"
    if button == MOUSE_RIGHT:
        return "erase" if shift else "obstacle"
    return None


def faster(steps: int) -> int:
    """The next number of steps per frame up the ladder."""
    return next((s for s in STEP_LADDER if s > steps), max(steps, STEP_LADDER[-1]))


def slower(steps: int) -> int:
    """The next number of steps per frame down the ladder (at least 1)."""
    return next((s for s in reversed(STEP_LADDER) if s < steps), 1)


def next_mode(mode: str, modes: tuple[str, ...]) -> str:
    """The view mode after ``mode``, cyclically."""
    return modes[(modes.index(mode) + 1) % len(modes)] if mode in modes else modes[0]


def scroll_radius(radius: float, notches: float, largest: float) -> float:
    """The brush radius after scrolling ``notches`` (up: larger), within [1, largest] cells."""
    return min(max(radius * SCROLL_FACTOR**notches, MIN_BRUSH_RADIUS), max(largest, MIN_BRUSH_RADIUS))


def orbit(camera: Camera, dx: float, dy: float) -> Camera:
    """The camera after a drag of ``(dx, dy)`` screen units (window coordinates, y down): the grid
    turns with the drag, as if held, so the camera goes the other way (drag right: the azimuth
    falls; drag down: the camera rises). The azimuth wraps to [-180, 180]."""
    azimuth = (camera.azimuth - ORBIT_DEGREES * dx + 180.0) % 360.0 - 180.0
    elevation = min(max(camera.elevation + ORBIT_DEGREES * dy, -MAX_ELEVATION), MAX_ELEVATION)
    return camera.replace(azimuth=azimuth, elevation=elevation)


def zoom(camera: Camera, notches: float) -> Camera:
    """The camera after scrolling ``notches`` (up: closer), its zoom within [0.2, 100]."""
    return camera.replace(zoom=min(max(camera.zoom * ZOOM_FACTOR**notches, MIN_ZOOM), MAX_ZOOM))


def next_axis(axis: str) -> str:
    return SLICE_AXES[(SLICE_AXES.index(axis) + 1) % 3]


def move_slice(index: int, cells: int, step: float) -> int:
    """The slice ``step`` cells on (rounded; scroll notches or a key's 1), within [0, cells - 1]."""
    return min(max(index + round(step), 0), cells - 1)


# --- where things are ---------------------------------------------------------------


@dataclass(frozen=True)
class Rect:
    """A rectangle in framebuffer pixels: lower-left corner ``(x, y)``, ``width`` x ``height``."""

    x: float
    y: float
    width: float
    height: float


def view_area(framebuffer_size: tuple[int, int], panel_width: float = 0.0) -> Rect:
    """The part of the framebuffer that shows the grid: all of it left of a panel ``panel_width``
    pixels wide at the right edge (0: no panel)."""
    width, height = framebuffer_size
    return Rect(0.0, 0.0, max(float(width) - panel_width, 1.0), float(height))


def fit(grid_size: tuple[int, int], area: Rect) -> Rect:
    """The largest rectangle of the grid's aspect ratio centred in ``area``: letterboxing
    (bars above and below) or pillarboxing (bars at the sides) where the aspects differ."""
    gw, gh = grid_size
    scale = min(area.width / gw, area.height / gh)
    width, height = gw * scale, gh * scale
    return Rect(area.x + (area.width - width) / 2.0, area.y + (area.height - height) / 2.0, width, height)


def window_to_framebuffer(
    position: tuple[float, float], window_size: tuple[int, int], framebuffer_size: tuple[int, int]
) -> tuple[float, float]:
    """A cursor position in framebuffer pixels (y up). On a HiDPI screen the framebuffer has more
    pixels than the window has screen units; the ratio is taken per axis."""
    (x, y), (ww, wh), (fw, fh) = position, window_size, framebuffer_size
    sx, sy = fw / max(ww, 1), fh / max(wh, 1)
    return x * sx, (wh - y) * sy


def framebuffer_to_window(
    pixel: tuple[float, float], window_size: tuple[int, int], framebuffer_size: tuple[int, int]
) -> tuple[float, float]:
    """The inverse of :func:`window_to_framebuffer`."""
    (px, py), (ww, wh), (fw, fh) = pixel, window_size, framebuffer_size
    sx, sy = fw / max(ww, 1), fh / max(wh, 1)
    return px / sx, wh - py / sy


def window_to_grid(
    position: tuple[float, float],
    window_size: tuple[int, int],
    framebuffer_size: tuple[int, int],
    viewport: Rect,
    grid_size: tuple[int, int],
) -> tuple[float, float]:
    """A cursor position (window coordinates) in grid coordinates; outside the grid when the
    cursor is in the letterbox bars or beyond the window, NaN when the window shows no grid."""
    if 0 in window_size or viewport.width <= 0 or viewport.height <= 0:  # a minimised window shows no grid
        return (math.nan, math.nan)
    px, py = window_to_framebuffer(position, window_size, framebuffer_size)
    gw, gh = grid_size
    return (px - viewport.x) / viewport.width * gw, (py - viewport.y) / viewport.height * gh


def grid_to_window(
    point: tuple[float, float],
    window_size: tuple[int, int],
    framebuffer_size: tuple[int, int],
    viewport: Rect,
    grid_size: tuple[int, int],
) -> tuple[float, float]:
    """The inverse of :func:`window_to_grid`: where a grid point is on the window."""
    (gx, gy), (gw, gh) = point, grid_size
    pixel = (viewport.x + gx / gw * viewport.width, viewport.y + gy / gh * viewport.height)
    return framebuffer_to_window(pixel, window_size, framebuffer_size)


def in_grid(point: tuple[float, float], grid_size: tuple[int, int]) -> bool:
    return 0.0 <= point[0] < grid_size[0] and 0.0 <= point[1] < grid_size[1]


def grid_for_area(area: Rect, pixels_per_cell: float) -> tuple[int, int]:
    """The grid that fills ``area`` at ``pixels_per_cell`` (``--grid window``)."""
    return max(int(area.width // pixels_per_cell), 1), max(int(area.height // pixels_per_cell), 1)


def window_size_for(
    grid_size: tuple[int, int],
    screen_size: tuple[int, int],
    panel_width: int = 0,
    panel_height: int = 0,
    fill: float = 0.85,
) -> tuple[int, int]:
    """A first window size: the grid at the largest whole number of pixels a cell (or shrunk, for a
    grid larger than the screen) that fits ``fill`` of the screen beside a panel ``panel_width``
    wide, and at least ``panel_height`` tall where the screen allows (the grid is letterboxed)."""
    gw, gh = grid_size
    room_w, room_h = screen_size[0] * fill - panel_width, screen_size[1] * fill
    scale = min(room_w / gw, room_h / gh)
    scale = math.floor(scale) if scale >= 1 else scale
    return max(int(gw * scale), 64) + panel_width, max(int(gh * scale), min(panel_height, int(room_h)), 64)


# --- what a drag does ---------------------------------------------------------------


def drag_velocity(
    previous: tuple[float, float] | None, current: tuple[float, float], elapsed: float, max_speed: float
) -> tuple[float, float]:
    """The drag's velocity in cells per unit time: the cursor's displacement in cells over the
    simulated time ``elapsed`` that passes while it moves (a frame's steps times dt), each
    component clamped to ``max_speed``. Zero before the drag has moved or while paused."""
    if previous is None or elapsed <= 0.0:
        return (0.0, 0.0)
    vx, vy = ((c - p) / elapsed for c, p in zip(current, previous))
    clamp = lambda v: min(max(v, -max_speed), max_speed)
    return clamp(vx), clamp(vy)


def smooth(previous: tuple[float, float], new: tuple[float, float], weight: float = 0.5) -> tuple[float, float]:
    """Exponential smoothing of the drag velocity: cursor events arrive unevenly between frames."""
    return tuple(weight * n + (1.0 - weight) * p for p, n in zip(previous, new))


def stroke_points(
    start: tuple[float, float] | None, end: tuple[float, float], spacing: float
) -> list[tuple[float, float]]:
    """Points from just after ``start`` to ``end`` at most ``spacing`` apart, so that a fast drag
    leaves no gaps; just ``[end]`` for a new stroke."""
    if start is None:
        return [end]
    length = math.dist(start, end)
    count = max(1, math.ceil(length / max(spacing, 1e-6)))
    return [tuple(s + (e - s) * k / count for s, e in zip(start, end)) for k in range(1, count + 1)]


def stroke_mask(
    grid_size: tuple[int, int], start: tuple[float, float] | None, end: tuple[float, float], radius: float
) -> np.ndarray:
    """(H, W) bool: the cells whose centre lies within ``radius`` of the segment ``start``-``end``
    (a disc at ``end`` for a new stroke)."""
    width, height = grid_size
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    bx, by = end
    ax, ay = end if start is None else start
    dx, dy = bx - ax, by - ay
    length2 = dx * dx + dy * dy
    t = np.zeros_like(xs) if length2 == 0 else np.clip(((xs - ax) * dx + (ys - ay) * dy) / length2, 0.0, 1.0)
    return (xs - (ax + t * dx)) ** 2 + (ys - (ay + t * dy)) ** 2 <= radius * radius
