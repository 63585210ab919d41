"""Simulation parameters: one validated dataclass.

Units are the grid's: lengths in cells, time in the unit that one step of
``dt`` advances, so velocities are cells per unit time.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, field

from .checks import at_most, choice, fail, in_range, number, snapped, vector

#: Distance, in cells, that every moved box keeps from a wall and from the edge
#: of the stencil, so that float rounding of ``offset + dt * velocity`` can never
#: put a sliver of mass where no receiver looks.
SAFETY_MARGIN = 1e-4

DENSITY_ESTIMATORS = ("kernel", "cell")
EQUATIONS_OF_STATE = ("tait", "moroz")
NEGATIVE_PRESSURES = ("keep", "clip")
STENCIL_RADII = (1, 2)
PIPELINES = ("fused", "separate", "blocked", "streamed")
STORAGES = ("fp32", "packed")
DIMENSIONS = (2, 3)

#: The shortest step: the speed limit ``R / dt`` and the packed velocities' scale stay far inside float32.
MIN_DT = 1e-6
DEFAULT_GRAVITY = (0.0, -0.004)
MIN_DIFFUSION_RADIUS = 0.01
MAX_DIFFUSION_RADIUS = 0.49
MAX_STIFFNESS = 1e6
MAX_EXPONENT = 10.0
#: Share of the limits on the viscosity that ``Params`` allows: a column at rest (docs/validation.md)
#: blew up just past the lattice's limit, and at 0.97 of it with ``r = 0.25``; on the 3x3 stencil, where
#: ``h^2/8`` is the tighter, a free blob's kinetic energy rose in some steps from 0.95 of it on.
VISCOSITY_MARGIN = 0.9
FLOAT32_TINY = 1.1754943508222875e-38  # float32's smallest normal number
MAX_MAGNITUDE = 1e6  # bound on gravity, densities and speeds: beyond it float32 physics is meaningless
MAX_MASS = 2.0**100  # the most mass write() puts in a cell (1.3e30, exact in float32); the step may gather more


@dataclass(frozen=True)
class Params:
    """Physical and numerical parameters of a simulation.

    dt:
        Time advanced by one step, in [1e-6, 100].
    diffusion_radius:
        Half-width ``r`` of the box over which reintegration spreads a
        particle's mass, in cells. At most 0.49 so that a box beside a wall
        fits inside its own cell, and 0.49 by default: a narrower box keeps a
        particle's mass in its cell until it has moved 0.5 - r, and the fluid
        then gathers in clumps and checkerboards (docs/validation.md).
    stencil_radius:
        ``R``: each cell gathers from the (2R+1)^2 cells around it (1 or 2).
    kernel_radius:
        Support ``h`` of the SPH kernel (Wendland C2), in cells.
        ``None`` means ``stencil_radius + 0.5``.
    rest_density:
        ``rho0``: the density at which pressure vanishes, in [1e-6, 1e6]; a full lattice of cells
        holding :attr:`rest_mass` each is at it (``rho0`` itself with the ``"cell"`` estimator).
    stiffness:
        ``k`` of the equation of state. A speed of sound (:attr:`speed_of_sound`) that carries
        pressure farther a step than the step carries mass, ``c dt > R - r``, is warned of when a
        simulation takes the parameters (:func:`stability_warning`).
    exponent:
        ``lambda`` of the Tait equation (unused by ``"moroz"``).
    viscosity:
        Kinematic viscosity ``nu`` (cells^2 per unit time), Morris's
        Laplacian form. Explicit, so ``viscosity * dt`` is bounded (:func:`viscosity_limit`: 0.9 of
        the tighter of ``kernel_radius^2 / 8`` and the lattice's von Neumann limit).
    gravity:
        Acceleration ``(gx, gy)`` (2D) or ``(gx, gy, gz)`` (3D); ``(0, -g)`` points down. In 3D
        a pair means ``(gx, gy, 0)``.
    density_estimator:
        ``"kernel"``: SPH sum ``sum_j m_j W(|x_i - x_j|, h)``;
        ``"cell"``: the cell's own mass, as in Moroz's and the thesis's shaders.
    equation_of_state:
        ``"tait"``: ``k((rho/rho0)^lambda - 1)``;
        ``"moroz"``: ``k rho (rho/rho0 - 1)``.
    negative_pressure:
        ``"clip"`` (the default): ``max(p, 0)``, so the density deficit of a free surface or
        a wall gives no tension (the common weakly compressible treatment): a box full of
        fluid at rest without gravity, holding at most :attr:`rest_mass` a cell, stays at rest
        (exactly on the 3x3 stencil where float32 holds the sums of its masses exactly, as for
        ``rest_density = 1``, else and on 5x5 to float rounding; compressed, it piles up against
        the walls, whose density sums lack neighbours); ``"keep"``: the equation of state's
        value, whose tension at walls and surfaces sets fluid at rest moving and acts as a
        spurious surface tension (docs/validation.md).
    pipeline:
        ``"fused"``: one dispatch a step over shared-memory tiles (the state is read and written
        once); ``"separate"``: one dispatch a stage (density, forces, reintegration); ``"blocked"``:
        two steps a dispatch over shared-memory tiles with a halo of two steps' stencils (the
        state is read and written once every two steps; ``stencil_radius`` 1 only);
        ``"streamed"``: one dispatch a step, each work-group a strip of columns marching up the
        grid row by row (the state is read and written once; the halo is along x only). The same
        physics every way.
    storage:
        ``"fp32"``: 32 bytes a cell (48 in 3D); ``"packed"``: 16 (20 in 3D): 16-bit offsets and
        velocities, fp32 mass so conservation stays exact, 10-bit colour (mirror symmetry stays
        exact; the velocities' rounding lets momentum drift by 6e-4 to 4e-3 of its scale in 100
        steps, and the colour's rounding drifts the dye one way: small admixtures to a nearly pure
        cell round away); see ``shaders/include/layout.glsl``.
    max_speed:
        Per-component speed clamp. ``None`` means the largest speed the
        invariant ``dt * max_speed + diffusion_radius <= stencil_radius``
        allows, which is what makes mass conservation exact.
    """

    dt: float = 1.0
    diffusion_radius: float = MAX_DIFFUSION_RADIUS
    stencil_radius: int = 1
    kernel_radius: float | None = None
    rest_density: float = 1.0
    stiffness: float = 0.25
    exponent: float = 1.0
    viscosity: float = 0.1
    gravity: tuple[float, float] = DEFAULT_GRAVITY
    density_estimator: str = "kernel"
    equation_of_state: str = "tait"
    negative_pressure: str = "clip"
    max_speed: float | None = None
    pipeline: str = "separate"
    storage: str = "fp32"
    # set by the Simulation from its grid; unless given, 3 for a gravity of three components, else 2
    dim: int | None = field(default=None, repr=False)

    def __post_init__(self):
        set_ = lambda name, value: object.__setattr__(self, name, value)
        if self.dim is None:
            three = (isinstance(self.gravity, (tuple, list)) and len(self.gravity) == 3) or getattr(
                self.gravity, "shape", None
            ) == (3,)
            set_("dim", 3 if three else 2)
        if isinstance(self.dim, bool) or not isinstance(self.dim, numbers.Real) or self.dim not in DIMENSIONS:
            raise fail("dim", self.dim, "the grid has 2 or 3 dimensions")
        set_("dim", int(self.dim))
        radius = self.stencil_radius  # a whole number, as a scene's other counts are: not 2.0 nor True
        if isinstance(radius, bool) or not isinstance(radius, numbers.Integral) or radius not in STENCIL_RADII:
            raise fail("stencil_radius", radius, "choose 1 (3x3 stencil) or 2 (5x5 stencil)")
        set_("stencil_radius", int(radius))
        radius = self.stencil_radius
        set_("dt", in_range("dt", self.dt, MIN_DT, 100.0))
        r = snapped(number("diffusion_radius", self.diffusion_radius), MIN_DIFFUSION_RADIUS, MAX_DIFFUSION_RADIUS)
        if not MIN_DIFFUSION_RADIUS <= r <= MAX_DIFFUSION_RADIUS:
            raise fail(
                "diffusion_radius",
                self.diffusion_radius,
                f"must lie in [{MIN_DIFFUSION_RADIUS:g}, {MAX_DIFFUSION_RADIUS:g}]: a box of half-width r beside a wall "
                f"must fit inside its cell (2r < 1), and dt*max_speed + diffusion_radius <= stencil_radius",
            )
        set_("diffusion_radius", r)
        if self.kernel_radius is None:
            set_("kernel_radius", radius + 0.5)
        set_("kernel_radius", in_range("kernel_radius", self.kernel_radius, 0.5, radius + 0.5))
        set_("rest_density", in_range("rest_density", self.rest_density, 1.0 / MAX_MAGNITUDE, MAX_MAGNITUDE))
        set_("stiffness", in_range("stiffness", self.stiffness, 0.0, MAX_STIFFNESS))
        set_("exponent", in_range("exponent", self.exponent, 1.0, MAX_EXPONENT))
        choice("density_estimator", self.density_estimator, DENSITY_ESTIMATORS)
        largest_viscosity = viscosity_limit(self)
        if not 0.0 <= number("viscosity", self.viscosity) <= largest_viscosity:
            raise fail(
                "viscosity",
                self.viscosity,
                f"must lie in [0, {at_most(largest_viscosity)}] at dt = {self.dt:g} and kernel_radius = "
                f"{self.kernel_radius:g}: the explicit step is unstable beyond {VISCOSITY_MARGIN:g} x "
                "min(kernel_radius^2 / 8, the lattice's limit) / dt",
            )
        set_("viscosity", float(self.viscosity))
        gravity = self.gravity
        if self.dim == 3 and _is_pair(gravity):
            gravity = (*gravity, 0.0)
        if self.dim == 2 and isinstance(gravity, (tuple, list)) and len(gravity) == 3:
            raise fail("gravity", gravity, "expected 2 numbers (gx, gy): the grid is 2D")
        if self.dim == 3 and isinstance(gravity, (tuple, list)) and len(gravity) != 3:
            raise fail("gravity", gravity, "expected 3 numbers (gx, gy, gz), or 2 (gx, gy) with gz = 0")
        set_("gravity", vector("gravity", gravity, self.dim, -MAX_MAGNITUDE, MAX_MAGNITUDE))
        choice("equation_of_state", self.equation_of_state, EQUATIONS_OF_STATE)
        choice("negative_pressure", self.negative_pressure, NEGATIVE_PRESSURES)
        choice("pipeline", self.pipeline, PIPELINES)
        if self.dim == 3 and self.pipeline != "separate":
            raise fail("pipeline", self.pipeline, f"the {self.pipeline} pipeline is 2D only; in 3D choose 'separate'")
        if self.pipeline == "blocked" and radius != 1:
            raise fail(
                "stencil_radius",
                self.stencil_radius,
                "pipeline = 'blocked' allows only 1: two steps of a 5x5 stencil need a 40x40 tile in "
                "shared memory, 57 KiB, beyond the 32 KiB that GL promises",
            )
        choice("storage", self.storage, STORAGES)
        largest = self.largest_speed
        if self.max_speed is None:
            set_("max_speed", largest)
        else:
            speed = number("max_speed", self.max_speed)
            if speed < FLOAT32_TINY:  # below it the shaders' float32 holds 0, or a denormal they may flush to 0
                raise fail(
                    "max_speed", self.max_speed, f"must be > 0 (at least {FLOAT32_TINY:g}, float32's smallest normal)"
                )
            if speed > largest * (1 + 1e-12):
                raise ValueError(
                    f"max_speed = {self.max_speed!r} with dt = {self.dt:g} and diffusion_radius = "
                    f"{self.diffusion_radius:g} breaks the invariant dt*max_speed + diffusion_radius <= "
                    f"stencil_radius = {radius}: allowed max_speed <= {at_most(largest, 6)} "
                    f"(or a smaller diffusion_radius, or stencil_radius = 2)"
                )
            set_("max_speed", speed)

    @property
    def largest_speed(self) -> float:
        """Largest per-component speed that keeps every box inside the stencil."""
        return (self.stencil_radius - self.diffusion_radius) / self.dt

    @property
    def max_reach(self) -> float:
        """The farthest a particle moves a step along an axis: ``dt * max_speed``, and never so far
        that its box could leave the stencil (``R - r``, less :data:`SAFETY_MARGIN`)."""
        return min(self.dt * self.max_speed, self.stencil_radius - self.diffusion_radius - SAFETY_MARGIN)

    @property
    def speed_of_sound(self) -> float:
        """``c = sqrt(dp/drho)`` at the rest density, in cells per unit time: ``sqrt(k lambda / rho0)``
        for Tait, ``sqrt(k)`` for Moroz's."""
        return self.speed_of_sound_at(1.0)

    def speed_of_sound_at(self, compression: float) -> float:
        """``c`` at ``compression`` times the rest density: Tait's grows as ``compression^((lambda-1)/2)``,
        Moroz's ``sqrt(k (2 compression - 1))``."""
        if self.equation_of_state == "tait":
            return math.sqrt(self.stiffness * self.exponent / self.rest_density * compression ** (self.exponent - 1))
        return math.sqrt(self.stiffness * (2 * compression - 1))

    @property
    def lattice_density(self) -> float:
        """The density the estimator gives a full lattice of unit masses at the cell centres:
        ``sum_j W(|d_j|, h)`` over the stencil for ``"kernel"`` (in 2D 1.170 on the 3x3 stencil,
        1.014 on 5x5; in 3D 1.260 and 1.013), 1 for ``"cell"``."""
        if self.density_estimator == "cell":
            return 1.0
        from .reference import kernel_w, stencil

        h = self.kernel_radius
        return float(sum(kernel_w(math.hypot(*d), h, self.dim) for d in stencil(self.stencil_radius, self.dim)))

    @property
    def rest_mass(self) -> float:
        """The mass a cell of fluid at rest holds at the rest density (zero pressure) in the bulk:
        ``rest_density / lattice_density``. A full box at rest stays at rest holding at most this."""
        return self.rest_density / self.lattice_density

    def replace(self, **changes) -> Params:
        """A validated copy with ``changes`` applied (``max_speed`` follows unless given)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise TypeError(f"unknown parameter(s): {', '.join(sorted(unknown))}; known: {', '.join(field_names())}")
        current = dataclasses.asdict(self)
        if "max_speed" not in changes and self.max_speed == self.largest_speed:
            current["max_speed"] = None
        if (
            "kernel_radius" not in changes
            and "stencil_radius" in changes
            and self.kernel_radius == self.stencil_radius + 0.5
        ):
            current["kernel_radius"] = None
        if changes.get("dim") == 2 and "gravity" not in changes and self.gravity == (*DEFAULT_GRAVITY, 0.0):
            current["gravity"] = DEFAULT_GRAVITY  # the 3D default narrows to the plane
        current.update(changes)
        return Params(**current)


def _is_pair(vector) -> bool:
    """A tuple, list or 1D array of two items (``gravity = (gx, gy)``, which in 3D means gz = 0)."""
    return (isinstance(vector, (tuple, list)) and len(vector) == 2) or getattr(vector, "shape", None) == (2,)


def viscosity_limit(p: Params) -> float:
    """The largest viscosity ``p`` may have: :data:`VISCOSITY_MARGIN` of the tighter of ``h^2 / (8 dt)``
    and the von Neumann limit ``2 / (L dt)`` of Morris's operator on the lattice at rest (unit cells at
    the rest mass), ``L`` its rate for the fastest mode, the checkerboard ``(-1)^(x+y[+z])``. In 2D the
    von Neumann limit is 0.540 / dt on the 5x5 stencil (tighter than ``h^2/8 = 0.78``), so 0.486 / dt
    is allowed, and 0.459 / dt on the 3x3 one (looser than ``h^2/8 = 0.281``, so 0.253 / dt is allowed)."""
    from .reference import VISCOSITY_SOFTENING, kernel_dw, stencil

    h, dims = p.kernel_radius, p.dim
    offsets = stencil(p.stencil_radius, dims)
    lattice = p.lattice_density
    rate = 0.0
    for d in offsets:
        r = math.hypot(*d)
        if sum(d) % 2 == 0 or r >= h:
            continue  # the checkerboard moves pairs an odd number of cells apart, and only those
        # A pair's weight at rest: m (2 / rho) r W'(r) / (r^2 + eta^2 h^2), with m / rho = 1 / lattice;
        # the checkerboard doubles its v_ij.
        rate -= 2.0 * (2.0 / lattice) * r * kernel_dw(r, h, dims) / (r * r + VISCOSITY_SOFTENING * h * h)
    if rate == 0.0:  # no neighbour within the kernel's reach: the viscosity has no pair to act on
        return VISCOSITY_MARGIN * h * h / 8.0 / p.dt
    return VISCOSITY_MARGIN * min(h * h / 8.0, 2.0 / rate) / p.dt


#: Per stencil radius ``R``: below a diffusion radius, the share of ``R`` within which ``c dt`` keeps
#: the box settling. A block settling in a box under gravity (32 x 32, Tait's ``lambda = 1``, 1 000
#: steps) ran away from ``c dt = 0.7`` on the 3x3 stencil with ``r = 0.01`` to 0.1 (a transient
#: twice the quiet one's from 0.6 with 0.2; with 0.3 it settled up to ``R - r``), and from 1.7 on
#: the 5x5 with 0.05 (with 0.1 it settled up to ``R - r``). Wider boxes are bound by ``R - r``.
NARROW_BOX = {1: (0.25, 0.6), 2: (0.1, 0.8)}
#: The largest Tait exponent that the same block settled with, by stencil radius, from a diffusion
#: radius on (at ``c dt`` 0.1, 0.2 and 0.4, on 32 x 32): a narrow box lets cells clump, and a clump's
#: pressure grows as ``(rho/rho0)^lambda``. On 3x3 with ``r = 0.49``, 7 settled there, but it gained
#: energy in a longer run (docs/validation.md); 10 ran away there.
SETTLED_EXPONENT = {1: ((0.0, 1.0), (0.2, 2.0), (0.3, 4.0)), 2: ((0.0, 7.0), (0.1, MAX_EXPONENT))}


#: With the ``"cell"`` estimator the same block on 5x5 (``r = 0.49``, ``k`` 0.05 and 0.18, 3 000 steps)
#: settled up to Tait's exponent 4 (noisier than with the kernel estimator from 2 on) and ran away with 7.
CELL_SETTLED_EXPONENT = 4.0
#: The share of :func:`viscosity_limit` (that is, of ``nu dt``) within which the ``"cell"``
#: estimator's block settled (k = 0.05, 1 500 time units): on 5x5 at ``dt = 1`` up to 0.4 of the
#: limit (with 0.5 and more it gained up to 1.35 times the energy its fall frees), at ``dt`` 0.25
#: and 0.065 up to 0.2 (0.3 and more: up to 170 times); on 3x3 at ``dt = 0.25`` up to 0.2 (with 0.5:
#: 0.35 times), at ``dt = 1`` up to 0.9. A light cell's density is its own mass alone, so its
#: viscous coupling is strong. By stencil radius, at ``dt >= 1`` and below it.
CELL_VISCOSITY_SHARE = {1: (0.9, 0.2), 2: (0.4, 0.2)}


#: How dense the fluid's clumps get, by stencil radius ``R``: ``1 + CLUMPING[R] / r`` times the rest
#: density, where sound must stay within the step's reach. Fitted to where the block ran away with
#: Tait exponents 4 to 10 (on 5x5, ``c dt`` from 0.6 at ``r = 0.05`` to 1.6 at 0.25 for ``lambda = 7``,
#: 0.8 at 0.1 to 1.4 at 0.3 for 10, 1.4 up to 0.15 for 4; on 3x3, 0.2 to 0.5 for 3 to 10; ``nu = 0.1``).
CLUMPING = {1: 0.15, 2: 0.025}


def stability_warning(p: Params) -> str | None:
    """Why ``p`` was measured not to settle, or None: a speed of sound beyond the step's reach in the
    fluid's densest clumps (:data:`CLUMPING`; at the rest density with Tait's ``lambda = 1``), an
    exponent too stiff for the box (:data:`SETTLED_EXPONENT`, where Moroz's equation counts as
    ``lambda = 2``; :data:`CELL_SETTLED_EXPONENT` with Moroz's cell density), Moroz's cell density
    with the tension kept, or with a strong viscosity (:data:`CELL_VISCOSITY_SHARE`). A step moves mass at most ``R - r``
    cells, the weakly compressible bound on ``c dt`` (less with a narrow box: :data:`NARROW_BOX`);
    measured with ``lambda = 1`` and ``r = 0.49`` on a block settling under the default gravity (dt 1,
    3 000 steps), from ``c dt`` about 0.9 ``R`` on it never settled on the 3x3 stencil, and between
    ``R - r`` and that it settled, noisier than within reach. Measured in 2D with ``nu = 0.1`` (an
    inviscid fluid is less stable) and applied in 3D alike."""
    radius, r = p.stencil_radius, p.diffusion_radius
    narrow, share = NARROW_BOX[radius]
    reach = min(radius - r, share * radius) if r < narrow else radius - r
    said = []
    compression = 1.0 if p.equation_of_state == "tait" and p.exponent == 1.0 else 1.0 + CLUMPING[radius] / r
    c = p.speed_of_sound_at(compression)
    if c * p.dt > reach * (1 + 1e-5):  # the remedies the warning names, as printed, are within reach
        stiffness = p.stiffness * (reach / (c * p.dt)) ** 2  # c grows as sqrt(k)
        why = (
            "stencil_radius - diffusion_radius"
            if reach == radius - r
            else f"{share:g} stencil_radius, the most that boxes narrower than diffusion_radius = {narrow:g} settled within"
        )
        where = "" if compression == 1.0 else f" in the fluid's clumps, {compression:.3g} times as dense as at rest,"
        said.append(
            f"the speed of sound{where} c = {c:.6g} cells per unit time (stiffness = {p.stiffness:g}) gives c * dt = "
            f"{c * p.dt:.4g}, beyond the {reach:g} cells a step carries mass ({why}): pressure outruns the step "
            f"(fluid settling under gravity was noisier beyond it in our tests, and further on ran away); stiffness <= {stiffness:.6g} or "
            f"dt <= {reach / c:.6g} keeps sound within the step's reach"
        )
    settled = [exponent for smallest_r, exponent in SETTLED_EXPONENT[radius] if r >= smallest_r][-1]
    cell = p.density_estimator == "cell"
    capped = min(settled, CELL_SETTLED_EXPONENT) if cell else settled
    moroz = p.equation_of_state == "moroz"  # k rho (rho/rho0 - 1) grows as rho^2: Tait's exponent 2
    if (2.0 if moroz else p.exponent) > capped:
        what = "equation_of_state = 'moroz', whose pressure grows as rho^2," if moroz else f"exponent = {p.exponent:g}"
        what += " and density_estimator = 'cell'" if (2.0 if moroz else p.exponent) <= settled else ""
        settled = capped
        said.append(
            f"{what} with diffusion_radius = {r:g} on the {2 * radius + 1}x{2 * radius + 1} "
            f"stencil: fluid settling under gravity gained energy instead in our tests, since cells clump (the more, "
            f"the narrower the box) and a clump's pressure grows as (rho/rho0)^exponent; Tait's exponent <= "
            f"{settled:g} settled at this diffusion_radius"
            + (
                f", and on the 5x5 stencil (stencil_radius = 2) up to {CELL_SETTLED_EXPONENT if cell else 7.0:g} at any"
                if radius == 1
                else ""
            )
        )
    viscous_share = CELL_VISCOSITY_SHARE[radius][0 if p.dt >= 1.0 else 1]
    if cell and p.viscosity > viscous_share * viscosity_limit(p) * (1 + 1e-5):
        said.append(
            f"viscosity = {p.viscosity:g} with density_estimator = 'cell' at dt = {p.dt:g}: fluid settling under "
            f"gravity gained energy in our tests beyond {viscous_share:g} of the viscosity's limit here (a light "
            f"cell's density is its own mass alone); viscosity <= {viscous_share * viscosity_limit(p):.6g} settled"
        )
    if p.density_estimator == "cell" and p.negative_pressure == "keep":
        said.append(
            "density_estimator = 'cell' with negative_pressure = 'keep': fluid settling under gravity kept "
            "gaining energy in our tests (on 5x5 to 13 times what its fall frees); clip the negative pressure"
        )
    return "; ".join(said) or None


def field_names() -> list[str]:
    return [f.name for f in dataclasses.fields(Params) if f.repr]
