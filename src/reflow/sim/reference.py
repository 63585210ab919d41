"""The numpy reference of one step: the oracle that the GLSL passes are tested against.

Read it beside ``reflow/shaders/include/``: the kernels (``sph.glsl``), walls (``walls.glsl``)
and boxes (``boxes.glsl``) have twins of the same names here, and so have the three stages
of a cell in ``step.glsl``, ``sph_density``, ``forces_velocity`` and ``gather``, with their
ends ``start_forcing``, ``forced_velocity`` and ``gathered_cell``. The GLSL stages evaluate one
cell (the separate passes on a software renderer a column of cells, the fused and streamed
pipelines a tile or strip in shared memory) over helpers such as ``density_term`` and
``box_share``; these evaluate whole grids at once, one stencil offset at a time, with those
helpers' sums written out in their loops.

Arrays follow reflow's conventions: ``[y, x]`` indexing in 2D and ``[z, y, x]`` in 3D,
vectors ``(x, y[, z])`` in the last axis. Positions are *offsets* from the cell centre, in
``[-0.5, 0.5]``. The dimension is the length of the offset vectors.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from .params import SAFETY_MARGIN, Params

#: Pressure terms divide by ``max(rho, DENSITY_FLOOR * rest_density)``: a near-empty
#: cell is not torn apart by ``p / rho^2``.
DENSITY_FLOOR = 1e-3
#: ``rho / rest_density`` is capped here before the equation of state, so that
#: ``pow`` can never overflow float32.
MAX_DENSITY_RATIO = 1e3
#: Pressure is capped at this times ``rest_density**2`` (and at :data:`MAX_PRESSURE`): where it is
#: positive ``rho > rest_density``, so ``p / rho**2`` stays below this, and its sums over a stencil
#: inside float32, whatever the stiffness and exponent (an overflow would break the step's symmetry).
MAX_PRESSURE_OVER_RHO2 = 1e30
MAX_PRESSURE = 1e36
#: Squared softening (in units of ``h^2``) of Morris's viscosity ``1/(r^2 + eta^2)``.
VISCOSITY_SOFTENING = 0.01
#: Pairs closer than this are coincident: their kernel gradient has no direction.
MIN_DISTANCE = 1e-6


@dataclass
class State:
    """One particle per cell. ``offset`` and ``velocity`` are (H, W, 2) (3D: (D, H, W, 3)), ``mass``
    (H, W), ``colour`` (H, W, 3); ``solid`` (H, W) bool marks obstacle cells."""

    offset: np.ndarray
    velocity: np.ndarray
    mass: np.ndarray
    colour: np.ndarray
    solid: np.ndarray

    def copy(self) -> State:
        return State(
            *(np.array(a, copy=True) for a in (self.offset, self.velocity, self.mass, self.colour, self.solid))
        )


def stencil(radius: int, dims: int = 2):
    """Integer offsets ``(dx, dy[, dz])`` of the (2R+1)^dims stencil, x fastest, as the shaders
    loop (``stencil_offset`` in include/grid.glsl)."""
    span = range(-radius, radius + 1)
    return [tuple(reversed(d)) for d in itertools.product(span, repeat=dims)]


def neighbour(padded: np.ndarray, d, radius: int, shape) -> np.ndarray:
    """The field of the neighbour at offset ``d`` of every cell (padded by ``radius``)."""
    return padded[tuple(slice(radius + k, radius + k + n) for k, n in zip(reversed(d), shape))]


def pad(field: np.ndarray, radius: int, value, dims: int = 2) -> np.ndarray:
    widths = [(radius, radius)] * dims + [(0, 0)] * (field.ndim - dims)
    return np.pad(field, widths, constant_values=value)


def cell_centres(shape) -> np.ndarray:
    """Absolute centres ``(x, y[, z])`` of the cells of a grid of ``shape`` (``[y, x]`` or ``[z, y, x]``)."""
    axes = np.meshgrid(*(np.arange(n) + 0.5 for n in shape), indexing="ij")
    return np.stack(axes[::-1], axis=-1)


# --- SPH kernels (include/sph.glsl) -------------------------------------------------


def kernel_norm(h, dims: int = 2):
    """The Wendland C2 kernel's normalisation: ``7/(pi h^2)`` in 2D, ``21/(2 pi h^3)`` in 3D."""
    return 21.0 / (2.0 * np.pi * h**3) if dims == 3 else 7.0 / (np.pi * h * h)


def kernel_w(dist, h, dims: int = 2):
    """Wendland C2 kernel, support ``h``: ``kernel_norm(h) (1-q)^4 (1+4q)``."""
    q = np.minimum(dist / h, 1.0)
    return kernel_norm(h, dims) * (1.0 - q) ** 4 * (1.0 + 4.0 * q)


def kernel_dw(dist, h, dims: int = 2):
    """``dW/dr`` of :func:`kernel_w` (<= 0)."""
    q = np.minimum(dist / h, 1.0)
    return kernel_norm(h, dims) * (-20.0 * q * (1.0 - q) ** 3) / h


def tait_power(ratio, p: Params):
    """``ratio ** exponent`` (the shader multiplies for a whole exponent; float64 needs no care)."""
    return ratio**p.exponent


def equation_of_state(rho, p: Params):
    """Pressure from density: Tait ``k((rho/rho0)^lambda - 1)`` or Moroz ``k rho (rho/rho0 - 1)``;
    with ``negative_pressure="clip"`` never below 0."""
    ratio = np.minimum(rho / p.rest_density, MAX_DENSITY_RATIO)
    if p.equation_of_state == "tait":
        pressure = p.stiffness * (tait_power(ratio, p) - 1.0)
    else:
        pressure = p.stiffness * rho * (ratio - 1.0)
    pressure = np.minimum(pressure, max_pressure(p))
    return np.maximum(pressure, 0.0) if p.negative_pressure == "clip" else pressure


def max_pressure(p: Params) -> float:
    """The cap on pressure (:data:`MAX_PRESSURE_OVER_RHO2`), a uniform of the passes."""
    return min(MAX_PRESSURE_OVER_RHO2 * p.rest_density**2, MAX_PRESSURE)


def pair_factors(rho, p: Params):
    """A cell's own factors in the pair terms: ``p/rho^2`` and ``1/rho``, ``rho`` floored at
    ``DENSITY_FLOOR`` rest densities (float64 needs no care of the shader's ``rho^2`` overflow)."""
    rho_floored = np.maximum(rho, DENSITY_FLOOR * p.rest_density)
    return equation_of_state(rho, p) / (rho_floored * rho_floored), 1.0 / rho_floored


def pressure_term(p_over_rho2_i, p_over_rho2_j, m_j, grad):
    """Symmetric pressure acceleration of one pair: ``-m_j (p_i/rho_i^2 + p_j/rho_j^2) grad W``."""
    return -(m_j * (p_over_rho2_i + p_over_rho2_j))[..., None] * grad


def viscosity_term(nu, inv_rho_i, inv_rho_j, m_j, x_ij, grad, v_ij, h):
    """Morris's viscosity of one pair: ``nu m_j (1/rho_i + 1/rho_j) (x.gradW)/(r^2+eta^2) v_ij``."""
    r2 = np.sum(x_ij * x_ij, axis=-1)
    weight = nu * m_j * (inv_rho_i + inv_rho_j) * np.sum(x_ij * grad, axis=-1) / (r2 + VISCOSITY_SOFTENING * h * h)
    return weight[..., None] * v_ij


# --- passes ---------------------------------------------------------------------------


def brush_force(from_centre, velocity, radius, strength, brush_velocity):
    """The mouse brush: relaxes the velocity towards the drag's at ``strength`` per unit time,
    with a smooth ``(1 - q^2)^2`` falloff over ``radius``; ``from_centre`` is each particle's
    displacement from the brush's centre."""
    if strength <= 0:
        return np.zeros_like(velocity)
    q2 = np.sum(from_centre**2, axis=-1) / (radius * radius)
    w = np.where(q2 < 1.0, (1.0 - q2) ** 2, 0.0)
    return (strength * w)[..., None] * (np.asarray(brush_velocity, float) - velocity)


def sph_density(state: State, p: Params) -> np.ndarray:
    """SPH density of every cell with mass (the ``"kernel"`` estimator), or its mass (``"cell"``)."""
    m = state.mass.astype(np.float64)
    if p.density_estimator == "cell":
        return m
    radius, shape, dims = p.stencil_radius, m.shape, m.ndim
    o_i = state.offset.astype(np.float64)
    o_pad = pad(o_i, radius, 0.0, dims)
    m_pad = pad(m, radius, 0.0, dims)
    rho = np.zeros(shape)
    for d in stencil(radius, dims):
        x_ij = o_i - (np.array(d, float) + neighbour(o_pad, d, radius, shape))
        dist = np.sqrt(np.sum(x_ij * x_ij, axis=-1))
        rho += neighbour(m_pad, d, radius, shape) * kernel_w(dist, p.kernel_radius, dims)
    return np.where(m > 0, rho, 0.0)


def forces_velocity(state: State, p: Params, force_field: np.ndarray | None = None, brush=None) -> np.ndarray:
    """The forces pass: returns the new velocity of every cell (after walls and clamp).
    ``force_field`` (shape of the grid, then the vector) is an acceleration added to gravity;
    ``brush`` is ``(centre, radius, strength, velocity)``, see :func:`brush_force`."""
    radius, shape, dims = p.stencil_radius, state.mass.shape, state.mass.ndim
    h = p.kernel_radius
    o_i = state.offset.astype(np.float64)
    v_i = state.velocity.astype(np.float64)
    m_i = state.mass.astype(np.float64)
    rho = sph_density(state, p)
    p_over_rho2_i, inv_rho_i = pair_factors(rho, p)

    o_pad, v_pad = pad(o_i, radius, 0.0, dims), pad(v_i, radius, 0.0, dims)
    m_pad, rho_pad = pad(m_i, radius, 0.0, dims), pad(rho, radius, 0.0, dims)
    accel = start_forcing(o_i, v_i, p, force_field, brush)
    for d in stencil(radius, dims):
        if not any(d):
            continue
        m_j = neighbour(m_pad, d, radius, shape)
        p_over_rho2_j, inv_rho_j = pair_factors(neighbour(rho_pad, d, radius, shape), p)
        x_ij = o_i - (np.array(d, float) + neighbour(o_pad, d, radius, shape))
        dist = np.sqrt(np.sum(x_ij * x_ij, axis=-1))
        interacts = (m_j > 0) & (dist > MIN_DISTANCE) & (dist < h)
        safe = np.where(interacts, dist, 1.0)
        grad = (np.where(interacts, kernel_dw(safe, h, dims), 0.0) / safe)[..., None] * x_ij
        accel += pressure_term(p_over_rho2_i, p_over_rho2_j, m_j, grad)
        v_ij = v_i - neighbour(v_pad, d, radius, shape)
        accel += viscosity_term(p.viscosity, inv_rho_i, inv_rho_j, m_j, x_ij, grad, v_ij, h)
    velocity = forced_velocity(o_i, v_i, accel, pad(state.solid, radius, True, dims), p)
    return np.where((m_i > 0)[..., None], velocity, 0.0)


def start_forcing(offset, velocity, p: Params, force_field=None, brush=None) -> np.ndarray:
    """The acceleration of every cell before its neighbours': gravity, the force field, the brush."""
    accel = np.broadcast_to(np.array(p.gravity, float), velocity.shape).copy()
    if force_field is not None:
        accel += force_field
    if brush is not None:
        centre, *shape_and_velocity = brush
        from_brush = (cell_centres(offset.shape[:-1]) - np.asarray(centre, float)) + offset
        accel += brush_force(from_brush, velocity, *shape_and_velocity)
    return accel


def forced_velocity(offset, velocity, accel, solid_padded, p: Params) -> np.ndarray:
    """The velocity a step of ``accel`` gives, its displacement clamped and kept off the walls."""
    displacement = clamp_displacement(p.dt * (velocity + p.dt * accel), p)
    return confine_to_fluid(offset, displacement, solid_padded, p) / p.dt


# --- walls and clamp (include/walls.glsl) ---------------------------------------------


def clamp_displacement(displacement, p: Params):
    """Per-component clamp of ``dt*v``: the speed limit and the stencil invariant."""
    return np.clip(displacement, -p.max_reach, p.max_reach)


def box_overlaps_cell(lo, hi, n):
    """Whether the box ``[lo, hi]`` (per axis, own-centre coordinates) reaches cell offset ``n``,
    with half the safety margin of tolerance."""
    tol = 0.5 * SAFETY_MARGIN
    n = np.asarray(n, float)
    return np.all((hi > n - 0.5 - tol) & (lo < n + 0.5 + tol), axis=-1)


def box_passes_cell(offset, s, n, r):
    """Whether the box moved from ``offset`` by ``s`` passes through the cell at offset ``n``: it
    overlaps the cell during the move and ends beyond it (a wall one cell thick crossed in one
    step), past its far side along an axis where ``n`` is not zero, or (in 3D) out of a side it
    shares with the box's own row, as from the edge cell (1, 1, 0) into (1, 1, 1) across a
    diagonal wall. Along each axis the box overlaps the cell while the displacement lies in
    ``(lo, hi)``."""
    enter = np.zeros(offset.shape[:-1])
    leave = np.ones(offset.shape[:-1])
    beyond = np.zeros(offset.shape[:-1], bool)
    out_along_row = np.zeros(offset.shape[:-1], bool)
    apart = np.zeros(offset.shape[:-1], bool)
    for axis, n_a in enumerate(n):
        lo = n_a - 0.5 - r - offset[..., axis]
        hi = n_a + 0.5 + r - offset[..., axis]
        d = s[..., axis]
        still = d == 0.0
        apart |= still & ((lo >= 0.0) | (hi <= 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t_lo, t_hi = lo / d, hi / d
        enter = np.where(still, enter, np.maximum(enter, np.minimum(t_lo, t_hi)))
        leave = np.where(still, leave, np.minimum(leave, np.maximum(t_lo, t_hi)))
        if n_a != 0:
            beyond |= ~still & ((d >= hi) if n_a > 0 else (d <= lo))
        else:
            out_along_row |= ~still & ((d >= hi) | (d <= lo))
    return ~apart & (beyond | out_along_row) & (enter < leave)


def wall_limit(n, axis: int, offset, r: float):
    """The displacement along ``axis`` at which the box (half-width ``r``, at ``offset``) stops a
    margin short of the cell ``n``."""
    if n[axis] > 0:
        return n[axis] - 0.5 - r - offset[..., axis] - SAFETY_MARGIN
    return n[axis] + 0.5 + r - offset[..., axis] + SAFETY_MARGIN


def confine_to_fluid(offset, displacement, solid_padded, p: Params):
    """Shorten ``displacement`` so that the moved box touches no solid cell.

    1. along each axis, the box stops short of every solid cell in line with its cell;
    2. a box that reaches or passes through (:func:`box_passes_cell`) another solid cell retreats
       along the axis where that costs least, every retreat judged against step 1's displacement,
       so that their order (and a mirror image's) does not matter;
    3. if a box still touches or passes through a solid cell (step 2's retreats, each judged
       alone, can together send it through one: in 3D, back down into a layer it had left), it
       is confined to its own cell (always possible, since ``2 r < 1``).
    """
    radius = p.stencil_radius
    r = p.diffusion_radius
    shape, dims = offset.shape[:-1], offset.shape[-1]
    s = displacement.copy()
    offsets = [d for d in stencil(radius, dims) if any(d)]
    solid_of = {d: neighbour(solid_padded, d, radius, shape) for d in offsets}
    for n in offsets:  # 1: in line with the cell
        axes = [a for a in range(dims) if n[a] != 0]
        if len(axes) == 1:
            a = axes[0]
            bound = wall_limit(n, a, offset, r)
            clipped = np.minimum(s[..., a], bound) if n[a] > 0 else np.maximum(s[..., a], bound)
            s[..., a] = np.where(solid_of[n], clipped, s[..., a])
    retreated = s.copy()
    for n in offsets:  # 2: off the axes, along the cheapest axis (the first of equals)
        axes = [a for a in range(dims) if n[a] != 0]
        if len(axes) < 2:
            continue
        reached = box_overlaps_cell(offset + s - r, offset + s + r, n) | box_passes_cell(offset, s, n, r)
        hit = solid_of[n] & reached
        limits = {a: wall_limit(n, a, offset, r) for a in axes}
        # costs within the margin are equal (the first axis wins), as in the shader
        cheapest, cost = np.zeros(shape, int), np.abs(s[..., axes[0]] - limits[axes[0]])
        for i, a in enumerate(axes[1:], 1):
            c = np.abs(s[..., a] - limits[a])
            cheaper = c < cost - SAFETY_MARGIN
            cheapest, cost = np.where(cheaper, i, cheapest), np.where(cheaper, c, cost)
        for i, a in enumerate(axes):
            bound = np.minimum(retreated[..., a], limits[a]) if n[a] > 0 else np.maximum(retreated[..., a], limits[a])
            retreated[..., a] = np.where(hit & (cheapest == i), bound, retreated[..., a])
    s = retreated
    touching = np.zeros(shape, bool)  # 3: the fallback
    for n in offsets:
        touching |= solid_of[n] & (
            box_overlaps_cell(offset + s - r, offset + s + r, n) | box_passes_cell(offset, s, n, r)
        )
    own = np.clip(s, -0.5 + r - offset + SAFETY_MARGIN, 0.5 - r - offset - SAFETY_MARGIN)
    return np.where(touching[..., None], own, s)


# --- reintegration (include/boxes.glsl) ----------------------------------------------


def box_overlap(centre, k, r):
    """Share of the box ``[centre - r, centre + r]`` that falls in the cell ``[k - 0.5, k + 0.5]``,
    along one axis, both relative to the source cell's centre.

    Returns ``(fraction, middle)``: the fraction of the box's mass in the cell and the middle of the
    overlap relative to cell ``k``'s centre. Since ``2r < 1`` the box has at most two pieces: the one
    in cell ``k`` and the one beyond a face of it. The smaller piece's share is divided out and the
    larger takes exactly the rest, so the fractions of all receivers sum to 1 to one rounding, whatever
    ``r`` (that keeps mass conservation exact), and a mirrored box (``centre -> -centre``, ``k -> -k``)
    gets exactly the mirrored shares.
    """
    a = centre - r
    b = centre + r
    lo = np.maximum(a, k - 0.5)
    hi = np.minimum(b, k + 0.5)
    inside = hi - lo  # the piece in cell k (<= 0: none)
    outside = np.maximum(np.maximum((k - 0.5) - a, b - (k + 0.5)), 0.0)  # the piece beyond its faces
    smaller = np.minimum(inside, outside) / (b - a)
    share = np.where(inside < outside, smaller, np.where(outside < inside, 1.0 - smaller, 0.5))
    touches = inside > 0.0
    return np.where(touches, share, 0.0), np.where(touches, 0.5 * (lo + hi) - k, 0.0)


def gather(state: State, velocity: np.ndarray, p: Params) -> State:
    """The reintegration pass: move every particle by ``dt*v``, spread it over its box, gather."""
    radius, shape, dims = p.stencil_radius, state.mass.shape, state.mass.ndim
    r = p.diffusion_radius
    moved = state.offset.astype(np.float64) + p.dt * velocity
    pads = [
        pad(a, radius, 0.0, dims)
        for a in (moved, velocity, state.mass.astype(np.float64), state.colour.astype(np.float64))
    ]
    mass = np.zeros(shape)
    weighted_offset = np.zeros(shape + (dims,))
    weighted_velocity = np.zeros(shape + (dims,))
    weighted_colour = np.zeros(shape + (3,))
    for d in stencil(radius, dims):
        centre_j, v_j, m_j, c_j = (neighbour(a, d, radius, shape) for a in pads)
        fraction = np.ones(shape)
        middle = np.zeros(shape + (dims,))
        for axis in range(dims):
            f, middle[..., axis] = box_overlap(centre_j[..., axis], -d[axis], r)
            fraction = fraction * f
        share = fraction * m_j
        mass += share
        weighted_offset += share[..., None] * middle
        weighted_velocity += share[..., None] * v_j
        weighted_colour += share[..., None] * c_j
    return gathered_cell(mass, weighted_offset, weighted_velocity, weighted_colour, state.solid, p)


def gathered_cell(mass, weighted_offset, weighted_velocity, weighted_colour, solid, p: Params) -> State:
    """The cells of the gathered shares: their mass and the mass-weighted means (empty: zero)."""
    filled = mass > 0
    inv = np.where(filled, 1.0 / np.where(filled, mass, 1.0), 0.0)[..., None]
    speed = p.max_reach / p.dt  # the means, clamped against rounding only
    return State(
        offset=np.clip(weighted_offset * inv, -0.5, 0.5),
        velocity=np.clip(weighted_velocity * inv, -speed, speed),
        mass=mass,
        colour=np.clip(weighted_colour * inv, 0.0, 1.0),
        solid=solid.copy(),
    )


# --- sources and sinks (emit.glsl) ---------------------------------------------------

SOURCE_RATE, SOURCE_FILL, SINK_RATE, SINK_DRAIN, PAINT_FILL = 0, 1, 2, 3, 4


def emit(state: State, kind: int, covered: np.ndarray, amount: float, velocity=None, colour=(0.0, 0.0, 0.0)):
    """Apply one emitter to the fluid cells it ``covered``; returns (new state, change of total mass).

    Sources add ``amount`` a cell (``SOURCE_RATE``) or fill up to ``amount`` (``SOURCE_FILL``), give their
    cells the source's velocity and mix colour by mass; paint (``PAINT_FILL``) fills as a source and
    mixes the velocity by mass too, where it adds mass, so that the fluid there keeps its momentum;
    sinks remove up to ``amount`` a cell (``SINK_RATE``) or everything (``SINK_DRAIN``)."""
    new = state.copy()
    velocity = np.zeros(state.velocity.shape[-1]) if velocity is None else np.asarray(velocity, float)
    cells = covered & ~state.solid
    m = state.mass
    if kind in (SOURCE_RATE, SOURCE_FILL, PAINT_FILL):
        added = np.full(m.shape, amount) if kind == SOURCE_RATE else np.maximum(amount - m, 0.0)
        after = m + added
        safe = np.where(after > 0, after, 1.0)[..., None]
        mixed_colour = (m[..., None] * state.colour + added[..., None] * np.asarray(colour)) / safe
        mixed_offset = m[..., None] * state.offset / safe
        new.colour = np.where((cells & (after > 0))[..., None], mixed_colour, state.colour)
        new.offset = np.where((cells & (after > 0))[..., None], mixed_offset, state.offset)
        if kind == PAINT_FILL:
            mixed_velocity = (m[..., None] * state.velocity + added[..., None] * velocity) / safe
            new.velocity = np.where((cells & (added > 0))[..., None], mixed_velocity, state.velocity)
        else:
            new.velocity = np.where(cells[..., None], velocity, state.velocity)
    else:
        after = np.maximum(m - amount, 0.0) if kind == SINK_RATE else np.zeros_like(m)
    new.mass = np.where(cells, after, m)
    emptied = cells & (new.mass <= 0)
    for field in (new.offset, new.velocity, new.colour):
        field[emptied] = 0.0
    return new, float(new.mass.sum() - m.sum())


def step(state: State, p: Params, force_field: np.ndarray | None = None, brush=None) -> State:
    """One step without sources: forces, then reintegration."""
    return gather(state, forces_velocity(state, p, force_field, brush), p)
