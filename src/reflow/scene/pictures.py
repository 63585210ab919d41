"""Scenes made from a picture: its pixels become coloured fluid (``reflow animate``, and
``reflow view photo.png``), or its dark pixels become obstacles in a jet's way."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from ..io.images import image_size
from .schema import DEFAULT_STIR, Outputs, Scene, parse_scene


def picture_grid(image: str | Path, width: int) -> tuple[int, int]:
    """(width, height): a grid ``width`` cells wide whose height follows the picture's aspect."""
    w, h = image_size(image)
    return width, max(1, round(width * h / w))


def fluid_picture_scene(
    image: str | Path,
    width: int,
    height: int,
    *,
    stir: float = DEFAULT_STIR,
    gravity: float = 0.0,
    mass: str = "uniform",
    seed: int = 0,
    steps: int = 1000,
    outputs: Outputs | None = None,
) -> Scene:
    """The picture as coloured fluid (mass from its ``"uniform"`` opaque pixels, ``"alpha"`` or
    ``"brightness"``), without gravity unless asked, stirred gently (``stir`` = 0: still)."""
    force = f"kind = 'stir'\nstrength = {stir!r}\nwavelength = 0.6\nseed = {seed}" if stir > 0 else "kind = 'none'"
    text = f"""
[params]
gravity = [0.0, {0.0 - gravity!r}]

[[fluid]]
shape = "image"
file = {_toml_string(image)}
mass = "{mass}"

[force]
{force}
"""
    return _scene(image, width, height, steps, text, outputs)


def obstacle_picture_scene(image: str | Path, width: int, height: int, *, steps: int = 1000) -> Scene:
    """The picture's dark pixels as obstacles, in a jet that enters at the left and drains at the right
    (the built-in ``obstacles`` scene with another picture)."""
    text = f"""
[params]
gravity = [0.0, 0.0]

[[obstacles]]
shape = "image"
file = {_toml_string(image)}
select = "dark"

[[sources]]
position = [0.03, 0.5]
size = [0.03, 0.5]
velocity = [0.4, 0.0]
colour = [0.9, 0.5, 0.1]

[[sinks]]
position = [0.98, 0.5]
size = [0.03, 1.0]
"""
    return _scene(image, width, height, steps, text, None)


def _toml_string(path: str | Path) -> str:
    """The picture's absolute path as a TOML string: a checkpoint of the scene resumes from any folder."""
    return json.dumps(str(Path(path).resolve()))  # JSON's escapes are TOML's basic string's


def _scene(image, width: int, height: int, steps: int, text: str, outputs: Outputs | None) -> Scene:
    """The scene of ``text`` on a ``width`` x ``height`` grid in fractions of it, kept as TOML so that a
    checkpoint holds it as it holds a scene file's."""
    head = f'[grid]\nwidth = {width}\nheight = {height}\nunits = "fraction"\n\n[run]\nsteps = {steps}\n'
    scene = parse_scene(head + text, Path(image).name)
    return scene if outputs is None else dataclasses.replace(scene, outputs=outputs)
