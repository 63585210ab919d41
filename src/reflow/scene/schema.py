"""Scene files (TOML): parsed with tomllib into validated dataclasses.

Every error names the file, the key path (``sources[1].radius``), the bad value and
what is allowed; unknown keys are refused with a "did you mean" suggestion. See
``docs/scenes.md`` for the format.
"""

from __future__ import annotations

import dataclasses
import difflib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..render.fields import FIELDS
from ..sim.params import Params, field_names
from ..sim.simulation import RENDER_MODES
from ..sim.validate import choice, fail, in_range, integer, vector

UNITS = ("cells", "fraction")
REGION_SHAPES = ("rectangle", "circle", "image", "all")
OBSTACLE_SHAPES = ("rectangle", "circle", "image")
FORCES = ("none", "stir")
FRAME_FORMATS = ("npz", "vti")
MAX_SIDE = 1 << 20
MAX_STEPS = 10**12


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the key."""


class _Table:
    """One TOML table being read: every key must be taken, or it is reported as unknown."""

    def __init__(self, data, path: str):
        if not isinstance(data, dict):
            raise fail(path, data, "expected a table")
        self.data, self.path, self.taken = data, path, set()

    def name(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def has(self, key: str) -> bool:
        return key in self.data

    def take(self, key: str, check, default=dataclasses.MISSING):
        self.taken.add(key)
        if key not in self.data:
            if default is dataclasses.MISSING:
                for typo in difflib.get_close_matches(key, list(self.data), n=1, cutoff=0.6):
                    raise fail(self.name(typo), self.data[typo], f"unknown key; did you mean {key!r}?")
                raise fail(self.name(key), None, "this key is required")
            return default
        return check(self.name(key), self.data[key])

    def tables(self, key: str) -> list[_Table]:
        """An array of tables (``[[key]]``)."""
        self.taken.add(key)
        items = self.data.get(key, [])
        if not isinstance(items, list):
            raise fail(self.name(key), items, f"expected an array of tables, written [[{key}]]")
        return [_Table(item, f"{self.name(key)}[{i}]") for i, item in enumerate(items)]

    def table(self, key: str) -> _Table | None:
        self.taken.add(key)
        return _Table(self.data[key], self.name(key)) if key in self.data else None

    def done(self, known=None) -> None:
        known = sorted(known if known is not None else self.taken)
        for key in self.data:
            if key not in self.taken:
                close = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
                hint = f"did you mean {close[0]!r}? " if close else ""
                where = f"in [{self.path}]" if self.path else "at the top level"
                raise fail(self.name(key), self.data[key], f"unknown key {where}; {hint}known keys: {', '.join(known)}")


def _string(name, value) -> str:
    if not isinstance(value, str) or not value.strip():
        raise fail(name, value, "expected a non-empty string")
    return value


def _bool(name, value) -> bool:
    if not isinstance(value, bool):
        raise fail(name, value, "expected true or false")
    return value


def _choice(choices):
    return lambda name, value: choice(name, value, choices)


def _range(low, high, low_open=False):
    return lambda name, value: in_range(name, value, low, high, low_open=low_open)


def _int(low, high):
    return lambda name, value: integer(name, value, low, high)


def _vec(n, low=-1e6, high=1e6):
    return lambda name, value: vector(name, value, n, low, high)


def _strings(choices):
    def check(name, value):
        if not isinstance(value, list) or not value:
            raise fail(name, value, f"expected a list of names from {', '.join(choices)}")
        return tuple(choice(f"{name}[{i}]", v, choices) for i, v in enumerate(value))

    return check


_POSITIVE = _range(0.0, 1e6, low_open=True)


@dataclass(frozen=True)
class Shape:
    """A circle (``radius``) or a rectangle (``size``) centred at ``position``, in the scene's units."""

    position: tuple[float, float]
    radius: float | None = None
    size: tuple[float, float] | None = None

    @staticmethod
    def read(t: _Table, required: bool = True) -> Shape | None:
        position = t.take("position", _vec(2), None if not required else dataclasses.MISSING)
        radius = t.take("radius", _POSITIVE, None)
        size = t.take("size", _vec(2, 0.0, 1e6), None)
        if position is None and radius is None and size is None:
            return None
        if (radius is None) == (size is None):
            raise fail(t.name("radius"), radius, "give exactly one of radius (a circle) or size = [w, h] (a rectangle)")
        if size is not None and min(size) <= 0:
            raise fail(t.name("size"), list(size), "both sides must be > 0")
        return Shape(position, radius, size)


@dataclass(frozen=True)
class Picture:
    """An image file (resolved against the scene file's folder) covering the whole grid."""

    file: Path


def _picture(t: _Table, base: Path) -> Picture:
    file = base / t.take("file", _string)
    if not file.is_file():
        raise fail(t.name("file"), str(file), "no such image file")
    return Picture(file)


@dataclass(frozen=True)
class FluidRegion:
    shape: str
    area: Shape | None
    picture: Picture | None
    density: float | None  # None: the rest density
    velocity: tuple[float, float]
    colour: tuple[float, float, float]
    mass: str  # images only: where the mass comes from

    @staticmethod
    def read(t: _Table, base: Path) -> FluidRegion:
        shape = t.take("shape", _choice(REGION_SHAPES), "rectangle")
        area = Shape.read(t) if shape in ("rectangle", "circle") else None
        if area is not None and (area.radius is not None) != (shape == "circle"):
            raise fail(t.name("shape"), shape, "a circle takes radius, a rectangle takes size = [w, h]")
        picture = _picture(t, base) if shape == "image" else None
        region = FluidRegion(
            shape,
            area,
            picture,
            t.take("density", _POSITIVE, None),
            t.take("velocity", _vec(2), (0.0, 0.0)),
            t.take("colour", _vec(3, 0.0, 1.0), (1.0, 1.0, 1.0)),
            t.take("mass", _choice(("alpha", "brightness", "uniform")), "alpha") if shape == "image" else "alpha",
        )
        t.done()
        return region


@dataclass(frozen=True)
class Emitter:
    kind: str  # "source" or "sink"
    area: Shape
    velocity: tuple[float, float]
    colour: tuple[float, float, float]
    rate: float | None
    density: float | None

    @staticmethod
    def read(t: _Table, kind: str) -> Emitter:
        area = Shape.read(t)
        if kind == "source":
            velocity = t.take("velocity", _vec(2), (0.0, 0.0))
            colour = t.take("colour", _vec(3, 0.0, 1.0), (1.0, 1.0, 1.0))
            density = t.take("density", _POSITIVE, None)
        else:
            velocity, colour, density = (0.0, 0.0), (0.0, 0.0, 0.0), None
        rate = t.take("rate", _range(0.0, 1e9, low_open=True), None)
        if rate is not None and density is not None:
            raise fail(
                t.name("rate"), rate, "give either rate (mass per step) or density (fill to this mass), not both"
            )
        t.done()
        return Emitter(kind, area, velocity, colour, rate, density)


@dataclass(frozen=True)
class Obstacle:
    shape: str
    area: Shape | None
    picture: Picture | None
    select: str
    threshold: float
    colour: tuple[float, float, float] | None
    invert: bool

    @staticmethod
    def read(t: _Table, base: Path) -> Obstacle:
        shape = t.take("shape", _choice(OBSTACLE_SHAPES), "rectangle")
        area = Shape.read(t) if shape != "image" else None
        if area is not None and (area.radius is not None) != (shape == "circle"):
            raise fail(t.name("shape"), shape, "a circle takes radius, a rectangle takes size = [w, h]")
        picture = _picture(t, base) if shape == "image" else None
        select = t.take("select", _choice(("dark", "alpha", "colour")), "dark") if picture else "dark"
        obstacle = Obstacle(
            shape,
            area,
            picture,
            select,
            t.take("threshold", _range(0.0, 2.0), 0.5) if picture else 0.5,
            t.take("colour", _vec(3, 0.0, 1.0), None) if picture else None,
            t.take("invert", _bool, False) if picture else False,
        )
        if select == "colour" and obstacle.colour is None:
            raise fail(t.name("colour"), None, 'select = "colour" needs colour = [r, g, b]')
        t.done()
        return obstacle


@dataclass(frozen=True)
class Force:
    kind: str = "none"
    strength: float = 0.0  # peak acceleration, cells per unit time^2
    wavelength: float = 0.5  # in the scene's units
    seed: int = 0

    @staticmethod
    def read(t: _Table | None) -> Force:
        if t is None:
            return Force()
        force = Force(
            t.take("kind", _choice(FORCES), "stir"),
            t.take("strength", _range(0.0, 1e6), 0.002),
            t.take("wavelength", _POSITIVE, 0.5),
            t.take("seed", _int(0, 2**32 - 1), 0),
        )
        t.done()
        return force


@dataclass(frozen=True)
class VideoOutput:
    file: str
    mode: str = "colour"
    every: int = 10
    scale: int = 1
    fps: int = 30


@dataclass(frozen=True)
class FramesOutput:
    format: str
    folder: str
    every: int
    fields: tuple[str, ...]


@dataclass(frozen=True)
class DiagnosticsOutput:
    file: str
    every: int = 50
    tolerance: float = 1e-5


@dataclass(frozen=True)
class CheckpointOutput:
    folder: str
    every: int = 1000
    keep: int = 3


@dataclass(frozen=True)
class Outputs:
    video: VideoOutput | None = None
    frames: tuple[FramesOutput, ...] = ()
    diagnostics: DiagnosticsOutput | None = None
    checkpoints: CheckpointOutput | None = None

    @staticmethod
    def read(t: _Table | None) -> Outputs:
        if t is None:
            return Outputs()
        every = _int(1, MAX_STEPS)
        video = diagnostics = checkpoints = None
        if (v := t.table("video")) is not None:
            video = VideoOutput(
                v.take("file", _string),
                v.take("mode", _choice(RENDER_MODES), "colour"),
                v.take("every", every, 10),
                v.take("scale", _int(1, 64), 1),
                v.take("fps", _int(1, 240), 30),
            )
            v.done()
        frames = []
        for f in t.tables("frames"):
            frames.append(
                FramesOutput(
                    f.take("format", _choice(FRAME_FORMATS)),
                    f.take("folder", _string),
                    f.take("every", every, 100),
                    f.take("fields", _strings(FIELDS), ("mass", "velocity", "colour")),
                )
            )
            f.done()
        if (d := t.table("diagnostics")) is not None:
            diagnostics = DiagnosticsOutput(
                d.take("file", _string), d.take("every", every, 50), d.take("tolerance", _range(0.0, 1.0), 1e-5)
            )
            d.done()
        if (c := t.table("checkpoints")) is not None:
            checkpoints = CheckpointOutput(
                c.take("folder", _string), c.take("every", every, 1000), c.take("keep", _int(1, 10**6), 3)
            )
            c.done()
        t.done()
        return Outputs(video, tuple(frames), diagnostics, checkpoints)


@dataclass(frozen=True)
class Scene:
    """A whole scene: grid, parameters, initial fluid, emitters, obstacles, force, run length, outputs."""

    width: int
    height: int
    units: str = "cells"
    params: Params = field(default_factory=Params)
    steps: int = 1000
    fluid: tuple[FluidRegion, ...] = ()
    sources: tuple[Emitter, ...] = ()
    sinks: tuple[Emitter, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    force: Force = field(default_factory=Force)
    outputs: Outputs = field(default_factory=Outputs)
    name: str = "scene"
    text: str = ""  # the TOML it was read from, kept in checkpoints
    base: Path = Path(".")  # the folder image paths are relative to


def _params(t: _Table | None) -> Params:
    if t is None:
        return Params()
    values = {key: t.take(key, lambda name, value: value) for key in list(t.data) if key in field_names()}
    t.done(known=field_names())
    if isinstance(values.get("gravity"), list):
        values["gravity"] = tuple(values["gravity"])
    try:
        return Params(**values)
    except ValueError as error:
        raise ValueError(f"params.{error}") from None


def parse_scene(text: str, name: str = "scene", base: Path = Path(".")) -> Scene:
    """A validated Scene from TOML text; errors are :class:`SceneError` naming ``name`` and the key."""
    try:
        data = tomllib.loads(text)
        top = _Table(data, "")
        grid = top.table("grid")
        if grid is None:
            raise fail("grid", None, "a scene needs a [grid] table with width and height")
        width = grid.take("width", _int(1, MAX_SIDE))
        height = grid.take("height", _int(1, MAX_SIDE))
        units = grid.take("units", _choice(UNITS), "cells")
        grid.done()
        run = top.table("run")
        steps = run.take("steps", _int(0, MAX_STEPS), 1000) if run else 1000
        if run:
            run.done()
        scene = Scene(
            width=width,
            height=height,
            units=units,
            params=_params(top.table("params")),
            steps=steps,
            fluid=tuple(FluidRegion.read(t, base) for t in top.tables("fluid")),
            sources=tuple(Emitter.read(t, "source") for t in top.tables("sources")),
            sinks=tuple(Emitter.read(t, "sink") for t in top.tables("sinks")),
            obstacles=tuple(Obstacle.read(t, base) for t in top.tables("obstacles")),
            force=Force.read(top.table("force")),
            outputs=Outputs.read(top.table("output")),
            name=name,
            text=text,
            base=base,
        )
        top.done()
        return scene
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{name}: not valid TOML: {error}") from None
    except ValueError as error:
        raise SceneError(f"{name}: {error}") from None


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as error:
        raise SceneError(f"{path}: cannot be read as a UTF-8 text file ({error})") from None
    return parse_scene(text, str(path), path.parent)
