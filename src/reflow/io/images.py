"""Images in: pictures as obstacles or as fluid, resampled to the grid.

Images load through Pillow, which refuses a picture of more than twice its
``MAX_IMAGE_PIXELS`` (179 million pixels by default) as a decompression bomb; every
failure is a ValueError that names the file and what is wrong.
Returned arrays follow reflow's convention: [y, x] with row 0 at the bottom.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from ..sim.checks import choice, fail, in_range, vector

OBSTACLE_SELECTIONS = ("dark", "alpha", "colour")
MASS_SOURCES = ("alpha", "brightness", "uniform")
#: Pillow's modes of greys wider than 8 bits, and their full scale (16-bit PNGs open as "I" or "I;16").
WIDE_GREYS = {"I": 65535.0, "I;16": 65535.0, "I;16B": 65535.0, "I;16L": 65535.0, "F": 1.0}
# Rec. 709 luma weights: brightness as people see it.
LUMA = np.array([0.2126, 0.7152, 0.0722])


def _open(path: Path, name: str = "image") -> tuple[Image.Image, np.ndarray | None]:
    """The decoded RGBA image and, for greys wider than 8 bits, their float32 values in [0, 1] (the
    RGBA's are rounded to 8 bits); or a ValueError that names it ``name`` and says why not."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)  # from half the limit: a big photo
            with Image.open(path) as image:
                image.load()
                return _as_rgba(ImageOps.exif_transpose(image))
    except FileNotFoundError:
        raise fail(name, str(path), "no such file") from None
    except IsADirectoryError:
        raise fail(name, str(path), "is a folder, expected an image file") from None
    except UnidentifiedImageError:
        raise fail(name, str(path), "not an image Pillow can read (PNG, JPEG, GIF, BMP, TIFF, WebP, ...)") from None
    except Image.DecompressionBombError as error:
        raise fail(name, str(path), f"too large to load safely ({error})") from None
    except (OSError, SyntaxError, ValueError) as error:  # truncated or corrupt data
        raise fail(name, str(path), f"could not be decoded ({error})") from None


def _as_rgba(image: Image.Image) -> tuple[Image.Image, np.ndarray | None]:
    """8-bit RGBA, and wide greys' values (:func:`_open`); Pillow's own conversion clips 16-bit and
    float greys to 255 instead of scaling them."""
    if image.mode in WIDE_GREYS:
        values = np.asarray(image)
        grey = np.nan_to_num(values.astype(np.float64) / WIDE_GREYS[image.mode], nan=0.0)  # a NaN pixel is black
        grey = np.clip(grey, 0.0, 1.0)
        rebuilt = Image.fromarray(np.round(grey * 255.0).astype(np.uint8)).convert("RGBA")
        transparent = image.info.get("transparency")  # a PNG's tRNS: the one grey that is see-through
        if isinstance(transparent, int):
            alpha = np.where(values == transparent, 0, 255).astype(np.uint8)
            rebuilt.putalpha(Image.fromarray(alpha))
        return rebuilt, grey.astype(np.float32)
    return image.convert("RGBA"), None


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) in pixels."""
    return _open(Path(path))[0].size


def load_image(path: str | os.PathLike, size: tuple[int, int], *, name: str = "image") -> np.ndarray:
    """RGBA in [0, 1] as (H, W, 4) float64, resampled to ``size = (width, height)``, row 0 at the bottom.
    Colour is resampled with Lanczos' filter; alpha with one that does not ring (:func:`_mass_filter`)."""
    image = _open(Path(path), name)[0]
    resized = image.resize(tuple(size), Image.Resampling.LANCZOS)
    resized.putalpha(image.getchannel("A").resize(tuple(size), _mass_filter(image, size)))
    return np.asarray(resized, dtype=np.float64)[::-1] / 255.0


def _mass_filter(image: Image.Image, size: tuple[int, int]) -> Image.Resampling:
    """The filter for what becomes mass: area averages when shrinking, bilinear when enlarging. Neither
    rings, so no mass appears beside an edge, and neither takes a value outside its neighbours'."""
    shrinking = size[0] <= image.width and size[1] <= image.height
    return Image.Resampling.BOX if shrinking else Image.Resampling.BILINEAR


def load_fluid(
    path: str | os.PathLike, size: tuple[int, int], mass: str = "alpha", density: float = 1.0, *, name: str = "image"
) -> tuple[np.ndarray, np.ndarray]:
    """(mass (H, W), colour (H, W, 3)): the picture as coloured fluid, resampled to ``size = (width,
    height)``, row 0 at the bottom. Mass is ``density`` times each pixel's alpha (``"alpha"``) or its
    brightness times its alpha (``"brightness"``), or ``density`` wherever the pixel is not
    transparent (``"uniform"``), taken on the picture's own pixels and then resampled without
    ringing (:func:`_mass_filter`), so that neither a transparent nor a black pixel beside an edge gets mass;
    ``"uniform"`` fills the cells that lie on pixels that show (enlarging: the pixel under the
    cell's centre; shrinking: at least half the cell's area). Colour is resampled with Lanczos'
    filter."""
    choice("mass", mass, MASS_SOURCES)
    density = in_range("density", density, 0.0, 1e6, low_open=True)
    image, greys = _open(Path(path), name)
    size = tuple(size)
    # resampled in float32: in 8 bits a faint picture's averages and products round to nothing
    alpha = np.asarray(image.getchannel("A"), dtype=np.float32)
    resample = _mass_filter(image, size)
    if mass == "alpha":
        amount = Image.fromarray(alpha, "F")
    elif mass == "brightness":
        if greys is None:
            luma = np.asarray(image.convert("RGB"), dtype=np.float32) @ LUMA.astype(np.float32)
        else:  # a 16-bit or float picture's own greys, not their 8-bit rounding
            luma = greys * np.float32(255.0)
        amount = Image.fromarray(luma * alpha / np.float32(255.0), "F")
    else:
        amount = Image.fromarray(np.where(alpha > 0, np.float32(255.0), np.float32(0.0)), "F")
        if resample == Image.Resampling.BILINEAR:
            resample = Image.Resampling.NEAREST  # each cell takes the pixel it lies on, sharp at corners too
    resampled = np.asarray(amount.resize(size, resample), dtype=np.float64) / 255.0
    if mass == "uniform":
        resampled = (resampled >= 0.5).astype(np.float64)
    colour = np.asarray(image.resize(size, Image.Resampling.LANCZOS).convert("RGB"), dtype=np.float64) / 255.0
    return density * resampled[::-1], colour[::-1]


def luminance(rgba: np.ndarray) -> np.ndarray:
    return rgba[..., :3] @ LUMA


def obstacle_mask(rgba: np.ndarray, select: str = "dark", threshold: float = 0.5, colour=None):
    """Solid cells from an image: ``"dark"`` pixels (luminance below ``threshold``), opaque ones
    (``"alpha"`` above ``threshold``), or those within ``threshold`` (RGB distance) of ``colour``;
    "dark" and "colour" look only at the pixels that show (alpha above one half)."""
    choice("select", select, OBSTACLE_SELECTIONS)
    threshold = in_range("threshold", threshold, 0.0, 1.0 if select != "colour" else 2.0)
    if select == "dark":
        solid = (luminance(rgba) < threshold) & (rgba[..., 3] > 0.5)
    elif select == "alpha":
        solid = rgba[..., 3] > threshold
    else:
        if colour is None:
            raise fail("colour", colour, 'select = "colour" needs the colour of the obstacles, as [r, g, b] in [0, 1]')
        target = np.array(vector("colour", colour, 3, 0.0, 1.0))
        solid = (np.linalg.norm(rgba[..., :3] - target, axis=-1) < threshold) & (rgba[..., 3] > 0.5)
    return solid
