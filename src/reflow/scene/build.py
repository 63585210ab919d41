"""Building a Simulation from a Scene."""

from __future__ import annotations

import contextlib
import warnings

import numpy as np

from ..io.images import load_fluid, load_image, obstacle_mask
from ..io.numpy_files import load_npy
from ..sim import Simulation
from ..sim.checks import describe, fail, index_name
from ..sim.state import velocity_bound
from . import sdf
from .schema import Force, Obstacle, Primitive, Scene, SceneError, VoxelMask


class _Units:
    """Converts the scene's units to cells: ``"fraction"`` scales each coordinate (and each
    side of a box, and a cylinder's length) by the grid's side along it, and radii by the
    smallest side."""

    def __init__(self, scene: Scene, sides: tuple[int, ...]):
        self.fraction = fraction = scene.units == "fraction"
        self.scene_shape = scene.grid_size[::-1]  # the arrays' shape of the scene's own grid, before --size
        self.scale = tuple(float(n) for n in sides) if fraction else (1.0,) * len(sides)
        self.length_scale = float(min(sides)) if fraction else 1.0
        grid = " x ".join(map(str, sides))
        #: Said after an error about a converted value: the value is the scene's, in cells.
        self.note = f" (in cells: the scene's values are fractions of the {grid} grid)" if fraction else ""

    def position(self, p) -> tuple[float, ...]:
        return tuple(v * s for v, s in zip(p, self.scale))

    size = position

    def length(self, r: float) -> float:
        return r * self.length_scale

    def along(self, r: float, axis: int) -> float:
        return r * self.scale[axis]

    def direction(self, normal) -> tuple[float, ...]:
        """A plane's normal: stretching the axes by ``scale`` divides its components by it (the
        largest made 1 first, so that a tiny normal's do not underflow to 0)."""
        largest = max(abs(v) for v in normal)
        return tuple(v / largest / s for v, s in zip(normal, self.scale))


def distance(shape: Primitive, units: _Units, points: np.ndarray) -> np.ndarray:
    """The signed distance of ``points`` (cells) to ``shape`` (in the scene's units)."""
    kind = shape.kind
    if kind in ("rectangle", "box"):
        return sdf.box(points, units.position(shape.position), units.size(shape.size))
    if kind in ("circle", "sphere"):
        return sdf.sphere(points, units.position(shape.position), units.length(shape.radius))
    if kind == "capsule":
        return sdf.capsule(points, units.position(shape.start), units.position(shape.end), units.length(shape.radius))
    if kind == "plane":
        return sdf.plane(points, units.position(shape.position), units.direction(shape.normal))
    axis = sdf.AXES[shape.axis]
    if kind == "cylinder":
        radius, length = units.length(shape.radius), units.along(shape.length, axis)
        return sdf.cylinder(points, units.position(shape.position), radius, length, axis)
    return sdf.torus(points, units.position(shape.position), units.length(shape.radius), units.length(shape.tube), axis)


def shape_mask(shape: Primitive, units: _Units, centres: np.ndarray) -> np.ndarray:
    """Cells whose centre (``centres``: :func:`sdf.cell_centres` of the grid) lies in the shape. A
    rectangle or box spans ``[low, high)`` along each axis, so that ones that tile the grid meet
    without sharing cells (in fractions of an odd side their edges fall on cell centres)."""
    if shape.kind in ("rectangle", "box"):
        distance(shape, units, centres)  # its checks of the position and sides
        centre, half = np.array(units.position(shape.position)), np.array(units.size(shape.size)) / 2.0
        return ((centres >= centre - half) & (centres < centre + half)).all(axis=-1)
    return sdf.inside(distance(shape, units, centres))


def voxel_mask(mask: VoxelMask, units: _Units, grid_shape: tuple[int, ...], where: str) -> np.ndarray:
    """The grid's cells that the mask file marks; errors name ``where`` (the obstacle's key path)."""
    file = str(mask.file)
    data = load_npy(mask.file, f"{where}.file")
    index = index_name(len(grid_shape))
    holds = f"it holds an {describe(data)}"
    if data.ndim != len(grid_shape) or data.dtype.kind not in "biuf":
        raise fail(f"{where}.file", file, f"{holds}; expected a {len(grid_shape)}D boolean array indexed {index}")
    if data.dtype.kind != "b" and not np.isin(data, (0, 1)).all():
        raise fail(f"{where}.file", file, f"{holds}; expected booleans or 0/1")
    scaled_shape = tuple(n * mask.scale for n in data.shape)
    scaled = f" ({scaled_shape} at scale {mask.scale})" if mask.scale > 1 else ""
    resized = units.scene_shape != grid_shape  # by --size
    if mask.position is None and units.fraction and resized and scaled_shape == units.scene_shape:
        # a whole-grid mask scales with the grid, as fractions do
        return resample_mask(_enlarged(data.astype(bool), mask.scale), grid_shape)
    if any(n > side for n, side in zip(scaled_shape, grid_shape)):  # before enlarging it
        key, value = (f"{where}.scale", mask.scale) if mask.scale > 1 else (f"{where}.file", file)
        raise fail(key, value, f"{holds}{scaled}, which does not fit the grid's shape {grid_shape} (indexed {index})")
    solid = _enlarged(data.astype(bool), mask.scale)
    if mask.position is None:
        if solid.shape != grid_shape:
            if not resized:
                note = ""
            elif units.fraction:
                note = f"; resized from the scene's {units.scene_shape}, a mask of that shape is resampled to it"
            else:
                note = (
                    f"; the scene's grid {units.scene_shape} is resized to it, and a mask scales with the grid only "
                    'in units = "fraction"'
                )
            raise fail(
                f"{where}.file",
                file,
                f"{holds}{scaled}; expected the grid's shape {grid_shape} (indexed {index}), or a position to place "
                f"it{note}",
            )
        return solid
    corner = tuple(round(v) for v in units.position(mask.position))[::-1]  # [z, y, x] like the arrays
    if any(c < 0 or c + n > side for c, n, side in zip(corner, solid.shape, grid_shape)):
        raise fail(
            f"{where}.position",
            list(mask.position),
            f"the mask{scaled} placed at {index} = {corner} reaches beyond the grid's shape {grid_shape}",
        )
    placed = np.zeros(grid_shape, bool)
    placed[tuple(slice(c, c + n) for c, n in zip(corner, solid.shape))] = solid
    return placed


def _enlarged(mask: np.ndarray, scale: int) -> np.ndarray:
    """Each element of ``mask`` as a block of ``scale`` cells a side."""
    for axis in range(mask.ndim):
        mask = np.repeat(mask, scale, axis=axis)
    return mask


def resample_mask(mask: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``mask`` on a grid of ``shape``. Along an axis that grows, each cell takes the mask's cell its
    centre lies in; along one that shrinks, a cell is solid if any of the mask's cells it covers is, so
    that a wall one cell thick stays a wall."""
    for axis, (n, m) in enumerate(zip(shape, mask.shape)):
        if n >= m:
            mask = np.take(mask, np.minimum(((np.arange(n) + 0.5) * m / n).astype(int), m - 1), axis=axis)
        else:
            mask = np.logical_or.reduceat(mask, (np.arange(n) * m) // n, axis=axis)
    return mask


MIN_STIR_CELLS = 4  # a shorter wave is noise on the lattice, not a smooth stir


def stir_cells(force: Force, grid_shape: tuple[int, ...], length_scale: float) -> float:
    return 0.5 * min(grid_shape) if force.wavelength is None else force.wavelength * length_scale


def stir_field(force: Force, grid_shape: tuple[int, ...], length_scale: float) -> np.ndarray:
    """A smooth, divergence-free acceleration field: the curl of a sum of a few random sinusoidal
    vector potentials ``a sin(k.x + phase)`` of about ``wavelength`` (each curl is
    ``(k x a) cos(k.x + phase)``; in 2D ``a`` is z, a stream function), scaled to peak at ``strength``.
    The wavelength is in cells ``wavelength * length_scale``, by default half the smallest side."""
    cells = stir_cells(force, grid_shape, length_scale)
    rng = np.random.default_rng(force.seed)
    points = sdf.cell_centres(grid_shape)
    dims = points.shape[-1]
    field = np.zeros(points.shape)
    k0 = 2 * np.pi / cells
    for _ in range(4):
        if dims == 2:
            angle, phase = rng.uniform(0, 2 * np.pi, 2)
            k, potential = np.array([np.cos(angle), np.sin(angle), 0.0]), np.array([0.0, 0.0, 1.0])
        else:
            k, potential = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 3)))
            phase = rng.uniform(0, 2 * np.pi)
        amplitude = rng.uniform(0.5, 1.0)
        k = k0 * k
        wave = amplitude * np.cos(points @ k[:dims] + phase)
        field += wave[..., None] * np.cross(k, potential)[:dims]
    peak = np.abs(field).max()
    return field * (force.strength / peak) if peak > 0 else field


def grid_size_of(scene: Scene, size) -> tuple[int, ...]:
    """The grid a run of ``scene`` at ``size`` has: ``size``, refused if not of the scene's dimensions, or the scene's."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene = {scene!r} is not allowed: expected a Scene, such as reflow.scene.resolve(name) gives")
    if size is None:
        return scene.grid_size
    if isinstance(size, (str, bytes)) or not isinstance(size, (tuple, list, np.ndarray)):
        raise SceneError(f"{scene.name}: size = {size!r} is not allowed: expected (w, h) or (w, h, d) as integers")
    sides = tuple(size)
    if len(sides) != scene.dimensions:
        wanted = "WxH" if scene.dimensions == 2 else "WxHxD"
        raise SceneError(
            f"{scene.name}: size = {'x'.join(map(str, sides))} is not allowed: the scene is {scene.dimensions}D, "
            f"give {wanted}"
        )
    return sides


def scene_obstacles(scene: Scene, sides: tuple[int, ...], centres: np.ndarray | None = None) -> np.ndarray:
    """The solid cells of ``scene``'s obstacles on a grid of ``sides`` (``centres``: its
    :func:`sdf.cell_centres`, if made already)."""
    units, shape = _Units(scene, sides), tuple(sides[::-1])
    centres = sdf.cell_centres(shape) if centres is None else centres
    solid = np.zeros(shape, bool)
    for i, o in enumerate(scene.obstacles):
        try:
            cells = obstacle_cells(o, units, centres, f"obstacles[{i}]")
        except ValueError as error:
            raise SceneError(f"{scene.name}: {error}") from None
        if not cells.any():  # said, as a fluid region that covers nothing is refused; walls may be optional
            warnings.warn(f"{scene.name}: obstacles[{i}] covers no cell of the grid", stacklevel=3)
        solid |= cells
    return solid


def obstacle_cells(o: Obstacle, units: _Units, centres: np.ndarray, where: str) -> np.ndarray:
    """The cells an obstacle makes solid (``centres``: :func:`sdf.cell_centres` of the grid)."""
    grid_shape = centres.shape[:-1]
    if o.picture is not None:
        height, width = grid_shape
        rgba = load_image(o.picture.file, (width, height), name=f"{where}.file")
        solid = obstacle_mask(rgba, o.select, o.threshold, o.colour)
    elif o.mask is not None:
        solid = voxel_mask(o.mask, units, grid_shape, where)
    else:
        solid = shape_mask(o.area, units, centres)
    for removed in o.subtract:
        solid &= ~shape_mask(removed, units, centres)
    return ~solid if o.invert else solid


@contextlib.contextmanager
def _named_warnings(prefix: str):
    """The block's warnings said again once it is done: reflow's own (UserWarning) after ``prefix``,
    which names the scene and its table, any other as it came; where :func:`build` was called."""
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        yield
    for warning in said:
        named = warning.category is UserWarning
        warnings.warn(f"{prefix}{warning.message}" if named else warning.message, stacklevel=4)


def build(scene: Scene, size: tuple[int, ...] | None = None, ctx=None, *, simulation=None) -> Simulation:
    """A Simulation set up as ``scene`` describes; ``size`` overrides the grid, ``(w, h)`` or
    ``(w, h, d)`` as the scene has (scenes in ``"fraction"`` units scale with it).
    ``simulation(width, height, depth, params)`` makes the empty simulation instead, such as a
    reflow.parallel.DistributedSimulation."""
    sides = grid_size_of(scene, size)
    units = _Units(scene, sides)
    depth = sides[2] if len(sides) == 3 else None
    try:
        with _named_warnings(f"{scene.name}: params: "):
            if simulation is None:
                sim = Simulation(*sides[:2], depth, scene.params, ctx=ctx)
            else:
                sim = simulation(*sides[:2], depth, scene.params)
    except ValueError as error:  # a grid the device cannot hold: name the scene and its table
        raise SceneError(f"{scene.name}: grid: {error}") from None
    shape, dims = sim.shape, sim.dimensions
    rest = sim.params.rest_mass  # what a cell of fluid holds at rest at zero pressure
    centres = sdf.cell_centres(shape)  # once: every shape is evaluated there
    try:
        solid = scene_obstacles(scene, sides, centres)
        sim.set_obstacles(solid)

        mass = np.zeros(shape)
        momentum = np.zeros(shape + (dims,))
        dye = np.zeros(shape + (3,))
        fastest = velocity_bound(sim.params)
        for i, f in enumerate(scene.fluid):
            if max(abs(v) for v in f.velocity) > fastest:
                raise SceneError(
                    f"{scene.name}: fluid[{i}].velocity = {list(f.velocity)} is not allowed: its components must "
                    f"lie in [-{fastest:g}, {fastest:g}] (what the {sim.params.storage} storage holds at this dt)"
                )
            if max(abs(v) for v in f.velocity) > sim.params.max_speed:
                warnings.warn(
                    f"{scene.name}: fluid[{i}].velocity = {list(f.velocity)} is beyond max_speed = "
                    f"{sim.params.max_speed:g}: the first step clamps each component to it",
                    stacklevel=2,
                )
            density = f.density or rest
            if f.picture is not None:
                try:
                    m, colour = load_fluid(f.picture.file, sides[:2], f.mass, density, name=f"fluid[{i}].file")
                except ValueError as error:
                    raise SceneError(f"{scene.name}: {error}") from None
                if not (m > 0).any():
                    empty = "transparent or black" if f.mass == "brightness" else "transparent"
                    raise SceneError(
                        f"{scene.name}: fluid[{i}].file = {str(f.picture.file)!r} is not allowed: the picture is "
                        f"{empty} everywhere, so mass = {f.mass!r} gives no fluid"
                    )
            else:
                inside = np.ones(shape, bool) if f.area is None else shape_mask(f.area, units, centres)
                if not inside.any():
                    grid = " x ".join(map(str, sides))
                    raise SceneError(
                        f"{scene.name}: fluid[{i}].shape = {f.area.kind!r} is not allowed: it covers no cell "
                        f"of the {grid} grid (see its position and size)"
                    )
                m, colour = np.where(inside, density, 0.0), np.broadcast_to(np.array(f.colour), shape + (3,))
            if not (m[~solid] > 0).any():
                key, value = ("file", str(f.picture.file)) if f.picture is not None else ("shape", f.shape)
                raise SceneError(
                    f"{scene.name}: fluid[{i}].{key} = {value!r} is not allowed: obstacles fill all the cells "
                    "it covers, so it gives no fluid"
                )
            mass += m
            momentum += m[..., None] * np.array(f.velocity)
            dye += m[..., None] * colour
        mass[solid] = 0.0
        filled = np.where(mass > 0, mass, 1.0)[..., None]
        sim.write(mass=mass, velocity=momentum / filled, colour=np.clip(dye / filled, 0.0, 1.0))

        for group, emitters in (("sources", scene.sources), ("sinks", scene.sinks)):
            for i, e in enumerate(emitters):
                kwargs = {
                    "radius": None if e.area.radius is None else units.length(e.area.radius),
                    "size": None if e.area.size is None else units.size(e.area.size),
                }
                position = units.position(e.area.position)
                try:
                    with _named_warnings(f"{scene.name}: {group}[{i}]."):
                        if e.kind == "source":
                            sim.add_source(
                                position, velocity=e.velocity, colour=e.colour, rate=e.rate, density=e.density, **kwargs
                            )
                        else:
                            sim.add_sink(position, rate=e.rate, **kwargs)
                except ValueError as error:
                    raise SceneError(f"{scene.name}: {group}[{i}].{error}{units.note}") from None

        if scene.force.kind == "stir" and scene.force.strength > 0:
            cells = stir_cells(scene.force, shape, units.length_scale)
            if cells < MIN_STIR_CELLS:
                warnings.warn(
                    f"{scene.name}: force.wavelength = {scene.force.wavelength} is {cells:g} cells: a stir of "
                    f"fewer than {MIN_STIR_CELLS} cells a wave is noise on the lattice, not a smooth field",
                    stacklevel=2,
                )
            sim.set_force_field(stir_field(scene.force, shape, units.length_scale))
    except BaseException:
        sim.release()
        raise
    sim.scene = scene
    return sim
