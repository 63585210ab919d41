"""Building a Simulation from a Scene."""

from __future__ import annotations

import numpy as np

from ..io.images import fluid_from_image, load_image, obstacle_mask
from ..sim import Simulation
from .schema import Force, Scene, SceneError, Shape


class _Units:
    """Converts the scene's units to cells: ``"fraction"`` scales x by the width, y by the
    height, and radii by the smaller side."""

    def __init__(self, scene: Scene, width: int, height: int):
        fraction = scene.units == "fraction"
        self.sx, self.sy = (width, height) if fraction else (1.0, 1.0)
        self.sr = min(width, height) if fraction else 1.0

    def position(self, p):
        return (p[0] * self.sx, p[1] * self.sy)

    def size(self, s):
        return (s[0] * self.sx, s[1] * self.sy)

    def length(self, r):
        return r * self.sr


def shape_mask(shape: Shape, units: _Units, width: int, height: int) -> np.ndarray:
    """Cells whose centre lies in the shape."""
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    cx, cy = units.position(shape.position)
    if shape.radius is not None:
        r = units.length(shape.radius)
        return (xs - cx) ** 2 + (ys - cy) ** 2 <= r * r
    w, h = units.size(shape.size)
    return (np.abs(xs - cx) <= w / 2) & (np.abs(ys - cy) <= h / 2)


def stir_field(force: Force, width: int, height: int, length_scale: float) -> np.ndarray:
    """A smooth, divergence-free acceleration field: the curl of a sum of a few random
    sinusoidal stream functions of about ``wavelength``, scaled to peak at ``strength``."""
    rng = np.random.default_rng(force.seed)
    ys, xs = np.mgrid[0:height, 0:width] + 0.5
    ax = np.zeros((height, width))
    ay = np.zeros((height, width))
    k0 = 2 * np.pi / (force.wavelength * length_scale)
    for _ in range(4):
        angle, phase = rng.uniform(0, 2 * np.pi, 2)
        kx, ky = k0 * np.cos(angle), k0 * np.sin(angle)
        amplitude = rng.uniform(0.5, 1.0)
        wave = amplitude * np.cos(kx * xs + ky * ys + phase)  # d/dx and d/dy of sin(k.x + phase)
        ax += ky * wave  # d psi / dy
        ay -= kx * wave  # -d psi / dx
    field = np.stack([ax, ay], axis=-1)
    peak = np.abs(field).max()
    return field * (force.strength / peak) if peak > 0 else field


def build(scene: Scene, size: tuple[int, int] | None = None, ctx=None, *, simulation=None) -> Simulation:
    """A Simulation set up as ``scene`` describes; ``size`` overrides the grid (scenes in
    ``"fraction"`` units scale with it). ``simulation(width, height, params)`` makes the empty
    simulation instead, such as a reflow.parallel.DistributedSimulation."""
    width, height = size or (scene.width, scene.height)
    units = _Units(scene, width, height)
    sim = (
        Simulation(width, height, scene.params, ctx=ctx)
        if simulation is None
        else simulation(width, height, scene.params)
    )
    rest = scene.params.rest_density
    try:
        solid = np.zeros((height, width), bool)
        for i, o in enumerate(scene.obstacles):
            where = f"obstacles[{i}]"
            if o.picture is not None:
                rgba = _image(o.picture.file, width, height, f"{scene.name}: {where}")
                solid |= obstacle_mask(rgba, o.select, o.threshold, o.colour, o.invert)
            else:
                solid |= shape_mask(o.area, units, width, height)
        sim.set_obstacles(solid)

        mass = np.zeros((height, width))
        momentum = np.zeros((height, width, 2))
        dye = np.zeros((height, width, 3))
        for i, f in enumerate(scene.fluid):
            density = f.density or rest
            if f.picture is not None:
                rgba = _image(f.picture.file, width, height, f"{scene.name}: fluid[{i}]")
                m, colour = fluid_from_image(rgba, f.mass, density)
            else:
                inside = np.ones((height, width), bool) if f.area is None else shape_mask(f.area, units, width, height)
                m, colour = np.where(inside, density, 0.0), np.broadcast_to(np.array(f.colour), (height, width, 3))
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
                try:
                    if e.kind == "source":
                        sim.add_source(
                            units.position(e.area.position),
                            velocity=e.velocity,
                            colour=e.colour,
                            rate=e.rate,
                            density=e.density,
                            **kwargs,
                        )
                    else:
                        sim.add_sink(units.position(e.area.position), rate=e.rate, **kwargs)
                except ValueError as error:
                    raise SceneError(f"{scene.name}: {group}[{i}].{error}") from None

        if scene.force.kind == "stir" and scene.force.strength > 0:
            sim.set_force_field(stir_field(scene.force, width, height, units.sr if scene.units == "fraction" else 1.0))
    except BaseException:
        sim.release()
        raise
    sim.scene = scene
    return sim


def _image(file, width, height, where):
    try:
        return load_image(file, (width, height))
    except ValueError as error:
        raise SceneError(f"{where}.{error}") from None
