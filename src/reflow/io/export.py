"""Frames of simulation data for analysis: numpy ``.npz`` files, or VTK ``.vti`` images with a
``.pvd`` time series that ParaView opens.

Each frame holds the chosen fields of :data:`reflow.render.fields.FIELDS`: the state as
:meth:`Simulation.read` gives it, and fields derived from it by :mod:`reflow.render.fields`;
on 3D grids those of :data:`FIELDS_3D`.
Every file is written atomically: a failed write never destroys the file it would have
replaced.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Self
from xml.etree import ElementTree

import numpy as np
from pyevtk.hl import imageToVTK
from pyevtk.vtk import VtkGroup

from ..render.fields import compute, field_names
from ..sim.checks import fail, integer
from .atomic import atomic_path, checked_path, unwritable_folder
from .numpy_files import DAMAGED_FILE_ERRORS
from .series import MAX_FRAME, frame_number, remove_later_frames, resumed

DEFAULT_FIELDS = ("mass", "velocity", "colour")
#: The fields that :mod:`reflow.render.fields` gives on 3D grids (the vorticity is 2D only).
FIELDS_3D = ("mass", "velocity", "colour", "position", "density", "pressure", "speed", "solid")
PVD_NAME = "reflow.pvd"


class _Frames:
    """``frame_00000<suffix>``, ``frame_00001<suffix>``, ... in ``folder``; a context manager."""

    suffix = ""

    def __init__(self, folder: str | os.PathLike, fields=DEFAULT_FIELDS, *, first: int = 0):
        self.folder = checked_path("folder", folder)
        self.fields = field_names(fields)
        self.first = integer("first", first, 0, MAX_FRAME)  # a resumed run continues its numbers
        self.frames = self.first  # the next frame's number

    def __enter__(self) -> Self:
        if problem := unwritable_folder(self.folder):  # the folder itself is made by the first frame
            raise fail("folder", str(self.folder), f"{problem}; expected a folder (made if missing)")
        return self

    def __exit__(self, kind, error, traceback) -> None:
        return None

    @classmethod
    def resumed(cls, folder: str | os.PathLike, sim, every: int) -> tuple[int, bool]:
        """How a run resumed at ``sim``'s step, with a frame every ``every`` steps, continues the frames
        in ``folder``: the number of its first frame, one past the last there of that step or an
        earlier one, whatever the steps between the earlier run's frames were (where there is none,
        the number it would have in a run that never stopped, step // every); and whether those
        stop short of that step, the frames that a run which never stopped wrote between missing (a
        run interrupted before it, or another run's frames; :func:`~reflow.io.series.resumed`)."""
        earlier = cls._earlier_frames(Path(folder), sim) if sim.step_count else {}
        return resumed(earlier, *cls._now(sim, every), sim.step_count // every)

    @classmethod
    def _earlier_frames(cls, folder: Path, sim) -> dict[int, float]:
        """The frames in ``folder`` of ``sim``'s step or an earlier one: number -> their step (or time,
        as :meth:`_now` gives ``sim``'s)."""
        raise NotImplementedError

    @staticmethod
    def _now(sim, every: int) -> tuple[float, float]:
        """``sim``'s step and ``every`` steps, in the units of :meth:`_earlier_frames`."""
        return sim.step_count, every

    def write(self, sim) -> Path:
        """Write the next frame of ``sim`` (a :class:`reflow.Simulation`) and return its path.
        A frame whose write fails is written again by the next call. The first frame written
        replaces the folder's later ones, an earlier run's (:func:`remove_later_frames`)."""
        if sim.dimensions == 3:
            for name in self.fields:
                if name not in FIELDS_3D:
                    raise fail("fields", name, f"a 3D simulation has the fields {', '.join(FIELDS_3D)}")
        data = compute(sim.read(), self.fields, sim.params, sim.obstacles)
        path = self.folder / f"frame_{self.frames:05d}{self.suffix}"
        self._write(path, data, sim.step_count, sim.time, sim.dimensions)
        if self.frames == self.first:
            remove_later_frames(self.folder, self.suffix, self.frames)
        self.frames += 1
        return path

    def _write(self, path: Path, data: dict[str, np.ndarray], step: int, time: float, dims: int) -> None:
        raise NotImplementedError


class NpzFrames(_Frames):
    """Compressed numpy frames: ``np.load(path)`` gives each field as :meth:`Simulation.read`
    and :mod:`reflow.render.fields` give it (``[y, x]`` arrays, vectors ``(x, y)``; in 3D
    ``[z, y, x]`` and ``(x, y, z)``), plus the scalars ``step`` and ``time``."""

    suffix = ".npz"

    def _write(self, path, data, step, time, dims):
        with atomic_path(path) as temporary, open(temporary, "wb") as file:
            np.savez_compressed(file, step=np.int64(step), time=np.float64(time), **data)

    @classmethod
    def _earlier_frames(cls, folder, sim):
        steps = {}
        for path in folder.glob(f"frame_*{cls.suffix}"):
            if (number := frame_number(path.name, cls.suffix)) < 0:
                continue
            try:
                frame = np.load(path, allow_pickle=False)
                if not isinstance(frame, np.lib.npyio.NpzFile):  # an array of its own, not a frame
                    continue
                with frame:
                    step = int(frame["step"])
            except DAMAGED_FILE_ERRORS:  # a damaged frame is replaced
                continue
            if step <= sim.step_count:
                steps[number] = step
        return steps


def _vtk_cells(field: np.ndarray, dims: int):
    """A [y, x] or [z, y, x] field as pyevtk cell data: (W, H, D) arrays (D = 1 in 2D), which it
    writes x fastest as VTK wants; a vector field as a tuple of 3 components, z = 0 for (x, y)
    vectors."""
    if field.dtype == bool:
        field = field.astype(np.uint8)  # VTK has no boolean arrays
    as_cells = lambda a: np.ascontiguousarray(a.T) if dims == 3 else np.ascontiguousarray(a.T)[..., None]
    if field.ndim == dims:
        return as_cells(field)
    components = [field[..., i] for i in range(field.shape[-1])]
    if len(components) == 2:
        components.append(np.zeros_like(components[0]))
    return tuple(as_cells(c) for c in components)


class VtkFrames(_Frames):
    """VTK ImageData frames, ``frame_00000.vti``, ..., with one cell a grid cell (origin 0,
    spacing 1, so lengths are in cells; in 2D z collapsed, so filters see a 2D image) holding
    the fields as cell data (2D vectors with z = 0); and ``reflow.pvd``, the time series
    of every frame written so far with its ``time``, rewritten after each frame so that
    ParaView can open it at any time."""

    suffix = ".vti"

    def __init__(self, folder: str | os.PathLike, fields=DEFAULT_FIELDS, *, first: int = 0):
        super().__init__(folder, fields, first=first)
        self._listed = self._earlier(first)  # (file name, time) of each frame in the .pvd

    def _earlier(self, first: int) -> list[tuple[str, float]]:
        """The frames before number ``first`` that the folder's ``.pvd`` lists."""
        if first == 0:
            return []
        return [(name, time) for name, time in _listed(self.folder) if -1 < frame_number(name, self.suffix) < first]

    @classmethod
    def _earlier_frames(cls, folder, sim):
        listed = [(frame_number(name, cls.suffix), time) for name, time in _listed(folder)]
        return {number: time for number, time in listed if number >= 0 and time <= sim.time}

    @staticmethod
    def _now(sim, every):  # the .pvd keeps the frames' times
        return sim.time, every * sim.params.dt

    def _write(self, path, data, step, time, dims):
        with atomic_path(path) as temporary:
            imageToVTK(
                str(temporary.with_suffix("")),  # pyevtk adds the suffix
                origin=(0.0, 0.0, 0.0),
                spacing=(1.0, 1.0, 1.0 if dims == 3 else 0.0),  # a zero spacing: the image is flat in z
                cellData={name: _vtk_cells(field, dims) for name, field in data.items()},
            )
        listed = [*self._listed, (path.name, time)]
        with atomic_path(self.folder / PVD_NAME) as temporary:
            group = VtkGroup(str(temporary.with_suffix("")))
            for name, frame_time in listed:
                group.addFile(str(self.folder / name), sim_time=frame_time)
            group.save()
        self._listed = listed


def _listed(folder: Path) -> list[tuple[str, float]]:
    """(file name, time) of each frame that ``folder``'s ``.pvd`` lists (none if there is none); a
    damaged one is refused, since the series rewritten from it would lose the frames it lists."""
    try:
        entries = ElementTree.parse(folder / PVD_NAME).getroot().iter("DataSet")
        return [(e.get("file", ""), float(e.get("timestep", "nan"))) for e in entries]
    except FileNotFoundError:
        return []
    except (OSError, ElementTree.ParseError, ValueError) as error:
        raise fail(
            "folder",
            str(folder),
            f"its {PVD_NAME} cannot be read ({error}), and a resumed series would lose the frames it lists: "
            "repair or remove it",
        ) from None
