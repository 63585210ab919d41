"""Scenes made from a picture: its pixels become coloured fluid (``reflow animate``, and
``reflow view photo.png``), or its dark pixels become obstacles in a jet's way."""

from __future__ import annotations

from pathlib import Path

from ..io.images import image_size
from ..sim import Params
from .schema import Emitter, FluidRegion, Force, Obstacle, Outputs, Picture, Scene, Shape

#: The peak acceleration of the gentle stir a picture of fluid gets (``reflow animate``, ``reflow view photo.png``).
DEFAULT_STIR = 0.002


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
    image = Path(image)
    return Scene(
        width=width,
        height=height,
        units="fraction",
        params=Params(gravity=(0.0, -gravity)),
        steps=steps,
        fluid=(FluidRegion("image", None, Picture(image), None, (0.0, 0.0), (1.0, 1.0, 1.0), mass),),
        force=Force("stir", stir, 0.6, seed) if stir > 0 else Force(),
        outputs=outputs or Outputs(),
        name=image.name,
    )


def obstacle_picture_scene(image: str | Path, width: int, height: int, *, steps: int = 1000) -> Scene:
    """The picture's dark pixels as obstacles, in a jet that enters at the left and drains at the right
    (the built-in ``obstacles`` scene with another picture)."""
    image = Path(image)
    return Scene(
        width=width,
        height=height,
        units="fraction",
        params=Params(gravity=(0.0, 0.0)),
        steps=steps,
        sources=(Emitter("source", Shape((0.03, 0.5), size=(0.03, 0.5)), (0.4, 0.0), (0.9, 0.5, 0.1), None, None),),
        sinks=(Emitter("sink", Shape((0.98, 0.5), size=(0.03, 1.0)), (0.0, 0.0), (0.0, 0.0, 0.0), None, None),),
        obstacles=(Obstacle("image", None, Picture(image), "dark", 0.5, None, False),),
        name=image.name,
    )
