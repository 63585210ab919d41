"""Scene files (TOML): parsed with tomllib into validated dataclasses.

Every error names the file, the key path (``sources[1].radius``), the bad value and
what is allowed; unknown keys are refused with a "did you mean" suggestion. See
``docs/scenes.md`` for the format.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import os
import re
import stat
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..io.atomic import unusable_name, unwritable_file, unwritable_folder
from ..io.export import DEFAULT_FIELDS, FIELDS_3D
from ..io.images import MASS_SOURCES, OBSTACLE_SELECTIONS
from ..io.video import MAX_GIF_FPS, video_kind
from ..render.fields import FIELDS
from ..render.shading import RENDER_MODES, VOLUME_MODES
from ..sim.checks import choice, fail, in_range, integer, vector
from ..sim.emitters import ROUND, SQUARE
from ..sim.params import FLOAT32_TINY, Params, field_names

UNITS = ("cells", "fraction")
#: The keys each shape of :mod:`reflow.scene.sdf` takes; rectangle and circle are box and sphere.
PRIMITIVE_KEYS = {
    "rectangle": ("position", "size"),
    "box": ("position", "size"),
    "circle": ("position", "radius"),
    "sphere": ("position", "radius"),
    "capsule": ("start", "end", "radius"),
    "plane": ("position", "normal"),
    "cylinder": ("position", "radius", "length", "axis"),
    "torus": ("position", "radius", "tube", "axis"),
}
PRIMITIVES = tuple(PRIMITIVE_KEYS)
PRIMITIVES_3D_ONLY = ("cylinder", "torus")
REGION_SHAPES = (*PRIMITIVES, "image", "all")
OBSTACLE_SHAPES = (*PRIMITIVES, "image", "mask")
FORCES = ("none", "stir")
FRAME_FORMATS = ("npz", "vti")
MAX_SIDE = 1 << 20
MAX_STEPS = 10**12
#: The peak acceleration of a stir unless told: gentle (``reflow animate``, ``reflow view photo.png``).
DEFAULT_STIR = 0.002
MAX_SCENE_BYTES = 1 << 22  # a scene is a page of TOML: its text goes into every checkpoint
#: What the components of a vector are called, by the scene's dimensions.
COMPONENTS = {2: "[x, y]", 3: "[x, y, z]"}


class SceneError(ValueError):
    """A scene file that cannot be used; the message names the file and the key."""


class _Table:
    """One TOML table being read: every key must be taken, or it is reported as unknown."""

    def __init__(self, data, path: str, tables: list[_Table] | None = None):
        if not isinstance(data, dict):
            raise fail(path, data, "expected a table")
        self.data, self.path, self.taken = data, path, set()
        self.absent: set[str] = set()  # keys taken with their default, being absent
        self.tables_read = [] if tables is None else tables  # every table of the scene, in the order read
        self.tables_read.append(self)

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
                raise ValueError(f"{self.name(key)} is missing: this key is required")
            self.absent.add(key)
            return default
        return check(self.name(key), self.data[key])

    def tables(self, key: str) -> list[_Table]:
        """An array of tables (``[[key]]``)."""
        self.taken.add(key)
        if key not in self.data:
            self.absent.add(key)
        items = self.data.get(key, [])
        if not isinstance(items, list):
            raise fail(self.name(key), items, f"expected an array of tables, written [[{self.name(key)}]]")
        return [_Table(item, f"{self.name(key)}[{i}]", self.tables_read) for i, item in enumerate(items)]

    def table(self, key: str) -> _Table | None:
        self.taken.add(key)
        if key not in self.data:
            self.absent.add(key)
            return None
        return _Table(self.data[key], self.name(key), self.tables_read)

    def misspelt(self) -> ValueError | None:
        """The error of a key not taken that is close to an optional key found absent (``raduis``
        for ``radius``), or None: an error the absence led to would not name what was written."""
        for key in self.data:
            if key not in self.taken:
                for close in difflib.get_close_matches(key, sorted(self.absent), n=1, cutoff=0.7):
                    return fail(self.name(key), self.data[key], f"unknown key; did you mean {close!r}?")
        return None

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


def _video_file(name, value) -> str:
    video_kind(name, _string(name, value))
    return value


def _bool(name, value) -> bool:
    if not isinstance(value, bool):
        raise fail(name, value, "expected true or false")
    return value


def _choice(choices):
    return lambda name, value: choice(name, value, choices)


def _shape(shapes: tuple[str, ...], dims: int):
    """A shape's name: one of ``shapes``, listing in an error only those of ``dims`` dimensions
    (a 3D-only shape named in 2D is refused where it is read, saying so)."""
    listed = tuple(k for k in shapes if dims == 3 or k not in PRIMITIVES_3D_ONLY)
    return lambda name, value: value if isinstance(value, str) and value in shapes else choice(name, value, listed)


def _range(low, high, low_open=False):
    return lambda name, value: in_range(name, value, low, high, low_open=low_open)


def _int(low, high):
    return lambda name, value: integer(name, value, low, high)


def _vec(n, low=-1e6, high=1e6):
    return lambda name, value: vector(name, value, n, low, high)


def _point(dims, low=-1e6, high=1e6):
    """A vector of the scene's dimensions; a wrong length says which the scene is."""

    def check(name, value):
        if isinstance(value, list) and len(value) != dims:
            why = "it has grid.depth" if dims == 3 else "give grid.depth for a 3D scene"
            raise fail(name, value, f"expected {dims} numbers {COMPONENTS[dims]}: the scene is {dims}D ({why})")
        return vector(name, value, dims, low, high)

    return check


def _sides(dims):
    def check(name, value):
        sides = _point(dims, 0.0, 1e6)(name, value)
        if min(sides) <= 0:
            raise fail(name, value, "every side must be > 0")
        return sides

    return check


def _direction(dims):
    def check(name, value):
        direction = _point(dims)(name, value)
        if not any(direction):
            raise fail(name, value, "a normal must not be zero")
        return direction

    return check


def _strings(choices):
    def check(name, value):
        if not isinstance(value, list) or not value:
            raise fail(name, value, f"expected a list of names from {', '.join(choices)}")
        names = tuple(choice(f"{name}[{i}]", v, choices) for i, v in enumerate(value))
        if len(set(names)) < len(names):
            raise fail(name, value, "name each one once")
        return names

    return check


_POSITIVE = _range(0.0, 1e6, low_open=True)
_MASS = _range(FLOAT32_TINY, 1e6)  # float32's smallest normal on: a cell holds less as 0, or a denormal


@dataclass(frozen=True)
class Shape:
    """A circle or sphere (``radius``) or a rectangle or box (``size``) centred at ``position``, in
    the scene's units: the shape of a source or sink."""

    position: tuple[float, ...]
    radius: float | None = None
    size: tuple[float, ...] | None = None

    @staticmethod
    def read(t: _Table, dims: int) -> Shape:
        position = t.take("position", _point(dims))
        radius = t.take("radius", _POSITIVE, None)
        size = t.take("size", _sides(dims), None)
        if (radius is None) == (size is None):
            sides = "[w, h]" if dims == 2 else "[w, h, d]"
            raise fail(
                t.name("radius"),
                radius,
                f"give exactly one of radius (a {ROUND[dims]}) or size = {sides} (a {SQUARE[dims]})",
            )
        return Shape(position, radius, size)


@dataclass(frozen=True)
class Primitive:
    """A signed-distance shape of :mod:`reflow.scene.sdf` in the scene's units; the keys its
    ``kind`` does not take (:data:`PRIMITIVE_KEYS`) are None."""

    kind: str
    position: tuple[float, ...] | None = None  # the centre; a point on a plane
    size: tuple[float, ...] | None = None
    radius: float | None = None  # of a sphere, cylinder or capsule; a torus's ring
    length: float | None = None  # a cylinder's, along its axis
    axis: str | None = None  # "x", "y" or "z"
    tube: float | None = None  # a torus's thickness (radius of its tube)
    start: tuple[float, ...] | None = None  # a capsule's segment
    end: tuple[float, ...] | None = None
    normal: tuple[float, ...] | None = None  # a plane's, pointing out of the solid

    @staticmethod
    def read(t: _Table, kind: str, dims: int) -> Primitive:
        if kind in PRIMITIVES_3D_ONLY and dims == 2:
            shapes = ", ".join(repr(k) for k in PRIMITIVES if k not in PRIMITIVES_3D_ONLY)
            raise fail(t.name("shape"), kind, f"a 3D shape (give grid.depth); in 2D choose one of {shapes}")
        keys = PRIMITIVE_KEYS[kind]
        for key in t.data:
            if key not in keys and any(key in others for others in PRIMITIVE_KEYS.values()):
                raise fail(t.name("shape"), kind, f"a {kind} takes {', '.join(keys)}, not {key}")
        checks = {
            "position": _point(dims),
            "size": _sides(dims),
            "radius": _POSITIVE,
            "length": _POSITIVE,
            "axis": _choice(("x", "y", "z")),
            "tube": _POSITIVE,
            "start": _point(dims),
            "end": _point(dims),
            "normal": _direction(dims),
        }
        defaults = {"axis": "y"}
        return Primitive(
            kind, **{key: t.take(key, checks[key], defaults.get(key, dataclasses.MISSING)) for key in keys}
        )


def _primitive(t: _Table, shapes: tuple[str, ...], dims: int) -> Primitive:
    """A ``[[...]]`` table holding a primitive and nothing else."""
    primitive = Primitive.read(t, t.take("shape", _shape(shapes, dims), "rectangle"), dims)
    t.done()
    return primitive


@dataclass(frozen=True)
class Picture:
    """An image file (resolved against the scene file's folder) covering the whole grid."""

    file: Path


def _existing_file(t: _Table, base: Path, what: str) -> Path:
    file = base / t.take("file", _string)
    if problem := unusable_name(file):
        raise fail(t.name("file"), str(file), problem)
    if not file.is_file():
        if file.is_dir():
            problem = f"it is a folder; give the {what} file"
        else:
            problem = f"it is not a regular file; give the {what} file" if file.exists() else f"no such {what} file"
        raise fail(t.name("file"), str(file), problem)
    return file


def _picture(t: _Table, base: Path, dims: int) -> Picture:
    if dims == 3:
        raise fail(t.name("shape"), "image", "pictures are 2D only; in a 3D scene use a shape, or for obstacles a mask")
    return Picture(_existing_file(t, base, "image"))


@dataclass(frozen=True)
class VoxelMask:
    """A boolean array in a ``.npy`` file (indexed like the grid, ``[y, x]`` or ``[z, y, x]``, row 0
    at the bottom; bool or 0/1): each element ``scale`` cells a side, its first element at the cell
    ``position`` (in the scene's units). Without ``position`` it must cover the grid exactly."""

    file: Path
    position: tuple[float, ...] | None
    scale: int


@dataclass(frozen=True)
class FluidRegion:
    shape: str
    area: Primitive | None  # None: a picture, or "all"
    picture: Picture | None
    density: float | None  # None: Params.rest_mass, the mass of a cell at rest at zero pressure
    velocity: tuple[float, ...]
    colour: tuple[float, float, float]
    mass: str  # images only: where the mass comes from

    @staticmethod
    def read(t: _Table, base: Path, dims: int) -> FluidRegion:
        shape = t.take("shape", _shape(REGION_SHAPES, dims), "rectangle")
        area = Primitive.read(t, shape, dims) if shape in PRIMITIVES else None
        picture = _picture(t, base, dims) if shape == "image" else None
        if picture is not None and t.has("colour"):
            raise fail(t.name("colour"), t.data["colour"], "an image's fluid takes its colours from the picture")
        region = FluidRegion(
            shape,
            area,
            picture,
            t.take("density", _MASS, None),
            t.take("velocity", _point(dims), (0.0,) * dims),
            t.take("colour", _vec(3, 0.0, 1.0), (1.0, 1.0, 1.0)),
            t.take("mass", _choice(MASS_SOURCES), "alpha") if shape == "image" else "alpha",
        )
        t.done()
        return region


@dataclass(frozen=True)
class EmitterSpec:
    """A source or sink as a scene file gives it (the simulation's own is reflow.sim.emitters.Emitter)."""

    kind: str  # "source" or "sink"
    area: Shape
    velocity: tuple[float, ...]
    colour: tuple[float, float, float]
    rate: float | None
    density: float | None

    @staticmethod
    def read(t: _Table, kind: str, dims: int) -> EmitterSpec:
        area = Shape.read(t, dims)
        if kind == "source":
            velocity = t.take("velocity", _point(dims), (0.0,) * dims)
            colour = t.take("colour", _vec(3, 0.0, 1.0), (1.0, 1.0, 1.0))
            density = t.take("density", _MASS, None)
        else:
            velocity, colour, density = (0.0,) * dims, (0.0, 0.0, 0.0), None
        rate = t.take("rate", _range(FLOAT32_TINY, 1e9), None)
        if rate is not None and density is not None:
            raise fail(
                t.name("rate"), rate, "give either rate (mass per step) or density (fill to this mass), not both"
            )
        t.done()
        return EmitterSpec(kind, area, velocity, colour, rate, density)


@dataclass(frozen=True)
class Obstacle:
    """Solid cells: one shape, a picture's selected pixels or a voxel mask, less the cells of the
    ``subtract`` shapes, all of it inverted (everything else is solid) if ``invert``."""

    shape: str
    area: Primitive | None
    picture: Picture | None
    select: str
    threshold: float
    colour: tuple[float, float, float] | None
    invert: bool
    subtract: tuple[Primitive, ...] = ()
    mask: VoxelMask | None = None

    @staticmethod
    def read(t: _Table, base: Path, dims: int) -> Obstacle:
        shape = t.take("shape", _shape(OBSTACLE_SHAPES, dims), "rectangle")
        area = Primitive.read(t, shape, dims) if shape in PRIMITIVES else None
        picture = _picture(t, base, dims) if shape == "image" else None
        mask = None
        if shape == "mask":
            mask = VoxelMask(
                _existing_file(t, base, ".npy mask"),
                t.take("position", _point(dims), None),
                t.take("scale", _int(1, MAX_SIDE), 1),
            )
        select = t.take("select", _choice(OBSTACLE_SELECTIONS), "dark") if picture else "dark"
        if picture and select != "colour" and "colour" in t.data:
            raise fail(t.name("colour"), t.data["colour"], f'only select = "colour" uses it (select = {select!r} here)')
        obstacle = Obstacle(
            shape,
            area,
            picture,
            select,
            t.take("threshold", _range(0.0, 2.0 if select == "colour" else 1.0), 0.5) if picture else 0.5,
            t.take("colour", _vec(3, 0.0, 1.0), None) if picture and select == "colour" else None,
            t.take("invert", _bool, False),
            tuple(_primitive(s, PRIMITIVES, dims) for s in t.tables("subtract")),
            mask,
        )
        if select == "colour" and obstacle.colour is None:
            raise fail(t.name("colour"), None, 'select = "colour" needs colour = [r, g, b]')
        t.done()
        return obstacle


@dataclass(frozen=True)
class Force:
    kind: str = "none"
    strength: float = 0.0  # peak acceleration, cells per unit time^2
    wavelength: float | None = None  # in the scene's units; None: half the grid's smallest side
    seed: int = 0

    @staticmethod
    def read(t: _Table | None) -> Force:
        if t is None:
            return Force()
        kind = t.take("kind", _choice(FORCES), "stir")
        if kind == "none":
            for key in ("strength", "wavelength", "seed"):
                if key in t.data:
                    raise fail(t.name(key), t.data[key], 'only kind = "stir" uses it (kind = "none" here)')
            t.done()
            return Force()
        force = Force(
            kind,
            t.take("strength", _range(0.0, 1e6), DEFAULT_STIR),
            t.take("wavelength", _POSITIVE, None),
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

    def check_paths(self, where: str, protected: dict[str, str | os.PathLike] | None = None) -> None:
        """Refuse, before a run starts, an output that names a folder where it writes a file or a
        file where it writes a folder (on its way too), a file that another output, or one of
        ``protected`` (what each is: the scene file, a picture, a checkpoint resumed from), names as
        well, and a folder where another output, or a protected file, has a name the output writes.
        Output paths are relative to the working folder."""
        paths = []  # (key, path, the names written there if a folder): the files first, which folders must spare
        if self.diagnostics is not None:
            paths.append(("output.diagnostics.file", self.diagnostics.file, None))
        if self.video is not None:
            png = video_kind("file", self.video.file) == "png"
            paths.append(("output.video.file", self.video.file, FOLDER_FILES["png"] if png else None))
        paths += [(f"output.frames[{i}].folder", f.folder, FOLDER_FILES[f.format]) for i, f in enumerate(self.frames)]
        if self.checkpoints is not None:
            paths.append(("output.checkpoints.folder", self.checkpoints.folder, FOLDER_FILES["checkpoints"]))
        for key, path, _ in paths:  # before any is resolved: Path.resolve() raises for these
            if problem := unusable_name(Path(path)):
                raise SceneError(f"{where}: {key} = {str(path)!r} is not allowed: {problem}")
        users = {Path(path).resolve(): what for what, path in (protected or {}).items()}
        files = {Path(path).resolve(): key for key, path, names in paths if names is None}
        folders: dict[tuple[Path, str], str] = {}  # (folder, the names written there): the output writing them
        for key, path, names in paths:
            problem = _path_problem(Path(path), names is not None, users, files)
            if problem is None and names is not None:
                problem = _folder_problem(Path(path).resolve(), names, users, folders)
            if problem:
                raise SceneError(f"{where}: {key} = {str(path)!r} is not allowed: {problem}")
            users[Path(path).resolve()] = key
            if names is not None:
                folders[Path(path).resolve(), names.pattern] = key

    @staticmethod
    def read(t: _Table | None, dims: int) -> Outputs:
        if t is None:
            return Outputs()
        every = _int(1, MAX_STEPS)
        video = diagnostics = checkpoints = None
        if (v := t.table("video")) is not None:
            video = VideoOutput(
                v.take("file", _video_file),
                v.take("mode", _choice(RENDER_MODES if dims == 2 else VOLUME_MODES), "colour"),
                v.take("every", every, 10),
                v.take("scale", _int(1, 64), 1),
                v.take("fps", _int(1, 240), 30),
            )
            if video_kind(v.name("file"), video.file) == "gif" and video.fps > MAX_GIF_FPS:
                raise fail(
                    v.name("fps"),
                    video.fps,
                    f"a GIF's frame times are whole hundredths of a second: at most {MAX_GIF_FPS}",
                )
            v.done()
        frames = []
        for f in t.tables("frames"):
            frames.append(
                FramesOutput(
                    f.take("format", _choice(FRAME_FORMATS)),
                    f.take("folder", _string),
                    f.take("every", every, 100),
                    f.take("fields", _strings(FIELDS if dims == 2 else FIELDS_3D), DEFAULT_FIELDS),
                )
            )
            f.done()
        if (d := t.table("diagnostics")) is not None:
            diagnostics = DiagnosticsOutput(
                d.take("file", _string),
                d.take("every", every, 50),
                d.take("tolerance", _range(0.0, 1.0, low_open=True), 1e-5),
            )
            d.done()
        if (c := t.table("checkpoints")) is not None:
            checkpoints = CheckpointOutput(
                c.take("folder", _string), c.take("every", every, 1000), c.take("keep", _int(1, 10**6), 3)
            )
            c.done()
        t.done()
        return Outputs(video, tuple(frames), diagnostics, checkpoints)


#: The names each kind of folder output writes in its folder.
FOLDER_FILES = {
    "npz": re.compile(r"frame_\d{5,}\.npz"),
    "vti": re.compile(r"frame_\d{5,}\.vti|reflow\.pvd"),
    "png": re.compile(r"frame_\d{5,}\.png"),
    "checkpoints": re.compile(r"checkpoint_\d{10,}(\.npz)?"),
}


def _folder_problem(folder: Path, names: re.Pattern, users: dict[Path, str], folders: dict) -> str | None:
    """Why an output that writes files named ``names`` in ``folder`` would write over another's
    files, or over one of ``users`` (inputs and outputs by path), or None."""
    if (folder, names.pattern) in folders:
        return f"{folders[folder, names.pattern]} writes files of the same names there; give each output its own folder"
    for path, what in users.items():
        if path.parent == folder and names.fullmatch(path.name):
            return f"it would write over {what} ({path.name}); give the output another folder"
    return None


def _path_problem(target: Path, folder: bool, users: dict[Path, str], files: dict[Path, str]) -> str | None:
    """Why an output cannot write ``target`` (a folder if ``folder``), or None; ``users`` are the
    paths already taken and what takes them, ``files`` the outputs' file paths and their keys."""
    if problem := unusable_name(target):
        return problem
    if not folder and target.is_dir():
        return "it is a folder; give the file's name"
    on_its_way = [target, *target.parents] if folder else list(target.parents)
    existing = next((p for p in on_its_way if p.exists()), None)
    if existing is not None and not existing.is_dir():
        return f"{'it' if existing == target else repr(str(existing))} is a file; give a folder"
    if problem := unwritable_folder(target) if folder else unwritable_file(target):
        return problem
    through = next((p for p in target.parents if p.resolve() in files), None)  # a file another output writes
    if through is not None:
        return f"{str(through)!r} is the file of {files[through.resolve()]}; give a folder"
    resolved = target.resolve()
    if resolved in users and (not folder or resolved in files):
        return f"{users[resolved]} is there too; give each output its own file"
    return None


@dataclass(frozen=True)
class Scene:
    """A whole scene: grid, parameters, initial fluid, emitters, obstacles, force, run length, outputs."""

    width: int
    height: int
    depth: int | None = None  # None: a 2D scene
    units: str = "cells"
    params: Params = field(default_factory=Params)
    steps: int = 1000
    fluid: tuple[FluidRegion, ...] = ()
    sources: tuple[EmitterSpec, ...] = ()
    sinks: tuple[EmitterSpec, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    force: Force = field(default_factory=Force)
    outputs: Outputs = field(default_factory=Outputs)
    name: str = "scene"
    text: str = ""  # the TOML it was read from, kept in checkpoints
    base: Path = Path(".")  # the folder image and mask paths are relative to
    #: A checkpoint's scene: :meth:`obstacle_files` as they were when its run read them (None: not known)
    obstacle_digests: tuple[str | None, ...] | None = None

    @property
    def dimensions(self) -> int:
        return 2 if self.depth is None else 3

    def check_output_paths(self) -> None:
        """:meth:`Outputs.check_paths`, with the files the scene is read from kept from being written over."""
        inputs = {"the scene file": self.name} if self.text and Path(self.name).is_file() else {}
        for kind, items in (("fluid", self.fluid), ("obstacles", self.obstacles)):
            for i, item in enumerate(items):
                for file in (item.picture, getattr(item, "mask", None)):
                    if file is not None:
                        inputs[f"{kind}[{i}].file"] = file.file
        self.outputs.check_paths(self.name, inputs)

    def obstacle_files(self) -> tuple[str | None, ...]:
        """The SHA-256 of each obstacle's picture or mask as it is now (None: a shape, or no such file)."""
        digests = []
        for o in self.obstacles:
            file = o.picture.file if o.picture is not None else o.mask.file if o.mask is not None else None
            digests.append(hashlib.sha256(file.read_bytes()).hexdigest() if file and file.is_file() else None)
        return tuple(digests)

    @property
    def grid_size(self) -> tuple[int, ...]:
        """(width, height) or (width, height, depth)."""
        return (self.width, self.height) if self.depth is None else (self.width, self.height, self.depth)


def _params(t: _Table | None, dims: int) -> Params:
    if t is None:
        return Params(dim=dims)
    values = {key: t.take(key, lambda name, value: value) for key in list(t.data) if key in field_names()}
    t.done(known=field_names())
    try:
        return Params(**values, dim=dims)
    except ValueError as error:
        raise ValueError(f"params.{error}") from None


def parse_scene(text: str, name: str = "scene", base: Path = Path(".")) -> Scene:
    """A validated Scene from TOML text; errors are :class:`SceneError` naming ``name`` and the key."""
    if not isinstance(text, str):
        raise SceneError(f"{name}: text = {type(text).__name__} is not allowed: expected the scene's TOML as a str")
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))  # a byte order mark, as some editors write, is dropped
    except tomllib.TOMLDecodeError as error:
        raise SceneError(f"{name}: not valid TOML: {error}") from None
    except RecursionError:  # tomllib reads nested arrays and tables by recursion
        raise SceneError(f"{name}: not a scene: its arrays or tables are nested too deeply to read") from None
    except ValueError:  # Python's limit on the digits of an integer it reads from text
        limit = sys.get_int_max_str_digits()
        raise SceneError(f"{name}: not a scene: an integer in it has more than {limit} digits") from None
    top = None
    try:
        top = _Table(data, "")
        grid = top.table("grid")
        if grid is None:
            raise ValueError("grid is missing: a scene needs a [grid] table with width and height (and depth in 3D)")
        width = grid.take("width", _int(1, MAX_SIDE))
        height = grid.take("height", _int(1, MAX_SIDE))
        depth = grid.take("depth", _int(1, MAX_SIDE), None)
        dims = 2 if depth is None else 3
        units = grid.take("units", _choice(UNITS), "cells")
        grid.done()
        run = top.table("run")
        steps = run.take("steps", _int(1, MAX_STEPS), 1000) if run else 1000
        if run:
            run.done()
        scene = Scene(
            width=width,
            height=height,
            depth=depth,
            units=units,
            params=_params(top.table("params"), dims),
            steps=steps,
            fluid=tuple(FluidRegion.read(t, base, dims) for t in top.tables("fluid")),
            sources=tuple(EmitterSpec.read(t, "source", dims) for t in top.tables("sources")),
            sinks=tuple(EmitterSpec.read(t, "sink", dims) for t in top.tables("sinks")),
            obstacles=tuple(Obstacle.read(t, base, dims) for t in top.tables("obstacles")),
            force=Force.read(top.table("force")),
            outputs=Outputs.read(top.table("output"), dims),
            name=name,
            text=text,
            base=base,
        )
        top.done()
        return scene
    except RecursionError:  # a value nested too deeply for the checks' own recursion
        raise SceneError(f"{name}: not a scene: its arrays or tables are nested too deeply to read") from None
    except ValueError as error:
        # the table being read when the error came is the last one made
        tables = [] if top is None else reversed(top.tables_read)
        misspelt = next(filter(None, (t.misspelt() for t in tables)), error)
        raise SceneError(f"{name}: {misspelt}") from None


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    try:
        with open(path, "rb") as file:  # a pipe too; a device such as /dev/zero never ends, so reading stops
            data = file.read(MAX_SCENE_BYTES + 1)
            # a pipe's folder (/dev/fd of `reflow run <(cat s.toml)`) holds no pictures: they are the caller's
            base = path.parent if stat.S_ISREG(os.fstat(file.fileno()).st_mode) else Path(".")
        if len(data) > MAX_SCENE_BYTES:
            raise SceneError(f"{path}: more than a scene file's {MAX_SCENE_BYTES} bytes")
        text = data.decode("utf-8")  # a byte order mark stays, for parse_scene to drop
    except FileNotFoundError:
        raise SceneError(f"{path}: no such scene file") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as error:
        hint = "; a picture is shown by reflow animate or reflow view" if isinstance(error, UnicodeDecodeError) else ""
        raise SceneError(f"{path}: cannot be read as a UTF-8 text file of a scene ({error}){hint}") from None
    except OSError as error:  # a device, a broken disk: named, not a bare errno
        raise SceneError(f"{path}: cannot be read ({error.strerror or error})") from None
    return parse_scene(text, str(path), base)
