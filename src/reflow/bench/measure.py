"""Measuring steps/s by wall clock, GPU time per pass by GL timer queries, and the memory
bandwidth achieved against a device-to-device copy measured in the same context."""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from ..gpu import compute_program
from ..gpu.context import make_current
from ..gpu.shaders import linear_groups
from ..gpu.timing import TIMER_QUERY, gpu_seconds, pass_seconds
from ..scene import build, resolve
from ..sim import Params, Simulation
from ..sim.capacity import device_info
from ..sim.simulation import STEPS_PER_DISPATCH
from ..sim.storage import motion_bytes
from .fragment import FragmentPipeline

#: The thesis's Table 1 (Intel UHD 620, OpenGL fragment passes): cells -> (fps range, ms reintegration, ms simulation).
THESIS_TABLE1 = {
    (200, 200): ("290-310", 1.140, 1.150),
    (500, 500): ("80-90", 5.264, 4.205),
    (800, 600): ("45-50", 9.443, 7.218),
    (1000, 1000): ("28-33", 17.947, 13.668),
    (1500, 1000): ("24-27", 21.375, 15.044),
}
DEFAULT_SIZES = (
    (200, 200),
    (500, 500),
    (800, 600),
    (1000, 1000),
    (1500, 1000),
    (2048, 2048),
    (4096, 4096),
    (8192, 8192),
)
#: ``reflow bench --3d``: cubes of voxels.
DEFAULT_SIZES_3D = ((64, 64, 64), (128, 128, 128), (256, 256, 256), (512, 512, 512))
CASES = ("thesis", "full")
THESIS_SCENES = {2: "two-sources", 3: "two-sources-3d"}
#: Variant name -> parameters that differ from the defaults.
VARIANTS = {
    "default": {},
    "stencil-2": {"stencil_radius": 2},
    "cell-density": {"density_estimator": "cell", "equation_of_state": "moroz"},
    "fused": {"pipeline": "fused"},
    "fused-cell-density": {"pipeline": "fused", "density_estimator": "cell", "equation_of_state": "moroz"},
    "packed": {"storage": "packed"},
    "fused-packed": {"pipeline": "fused", "storage": "packed"},
    # one dispatch a step, strips of columns marching up the grid (shaders/streamed.glsl)
    "streamed": {"pipeline": "streamed"},
    "streamed-packed": {"pipeline": "streamed", "storage": "packed"},
    # two steps a dispatch over shared-memory tiles with a two-step halo (temporal blocking)
    "blocked": {"pipeline": "blocked"},
    "blocked-packed": {"pipeline": "blocked", "storage": "packed"},
    # the thesis's pipeline: fragment passes over two RGBA32F textures, a 5x5 stencil
    "thesis-fragment": {"stencil_radius": 2},
}
FRAGMENT_VARIANTS = ("thesis-fragment",)  # full-domain case only: the fragment pipeline has no sources


def runs_in(variant: str, dims: int) -> bool:
    """Whether a variant exists in ``dims`` dimensions: the fused, blocked, streamed and fragment pipelines are 2D only."""
    return dims == 2 or (
        variant not in FRAGMENT_VARIANTS and VARIANTS[variant].get("pipeline", "separate") == "separate"
    )


TIMED_STEPS = 5  # steps timed pass by pass; the median is reported
TIMED_SECONDS = 0.5  # the wall-clock steps are repeated until they take at least this long
WALL_MARGIN = 0.05  # GPU time a step may exceed the wall clock's by this fraction (Result.gpu_time_above_wall)
LEAD_COPY_BYTES = 1 << 26  # the copies the GPU-timed steps are queued behind (queued_gpu_seconds)
WARM_UP_STEPS = 20  # at least: compile, allocate, page in
#: ... and for at least this long, so that a GPU has left its idle clocks before the timed steps
#: (20 steps of a small grid take well under a millisecond on an H100).
WARM_UP_SECONDS = 0.5
#: The thesis case is timed once this fraction of the fluid cells holds mass (the sources' jets
#: leave a few cells near the walls empty for a while, so "every cell" is taken as 99 %).
FILL_TARGET = 0.99
FILL_BATCH = 100  # steps between two looks at the fill (each look reads the diagnostics back)
#: Default cap on the filling's wall-clock time: the sources' inflow grows with the grid's side
#: and its area with the side squared, so the large grids are timed before they are full.
FILL_SECONDS = 60.0


@dataclass
class Fill:
    """The thesis scene stepped until (nearly) full: the state every variant's timed steps start from."""

    snapshot: dict  # Simulation.snapshot() of the filled state, with the scene's own parameters
    steps: int
    seconds: float
    fraction: float  # of the fluid cells holding mass when the filling stopped


@dataclass
class Result:
    case: str
    variant: str
    width: int
    height: int
    depth: int | None  # None on a 2D grid
    steps: int
    seconds: float
    steps_per_second: float
    cells_per_second: float
    gpu_ms: dict[str, float]
    gpu_ms_per_step: float
    host_efficiency: float  # wall-clock steps/s over what GPU time alone allows
    # GPU time a step above the wall clock's (by more than WALL_MARGIN): then the GPU figures are
    # not the GPU's own time. NVIDIA's timer queries read up to 30 times the wall clock on 3D
    # grids; timed pass by pass with a glFinish each (llvmpipe), small grids add its cost.
    gpu_time_above_wall: bool
    bytes_per_cell_step: int
    achieved_gbps: float
    copy_gbps: float
    bandwidth_fraction: float
    filled_fraction: float
    fill_steps: int  # steps run to fill the domain before the warm-up and the timed steps (0: full case)
    fill_seconds: float
    fill_fraction: float  # of the fluid cells holding mass when the warm-up began
    memory_bytes_per_cell: int
    cells: int = field(init=False)

    def __post_init__(self):
        self.cells = self.width * self.height * (self.depth or 1)

    def as_dict(self) -> dict:
        return asdict(self)


class _Copier:
    """A vec4 buffer-to-buffer copy shader over ``nbytes``: the bandwidth yardstick, and GPU work
    that touches nothing else."""

    def __init__(self, ctx, nbytes: int):
        self.program = compute_program(ctx, "copy.glsl")
        self.count = nbytes // 16
        self.source = ctx.buffer(reserve=self.count * 16)
        self.target = ctx.buffer(reserve=self.count * 16)
        self.groups = linear_groups(-(-self.count // 256))

    def run(self) -> None:
        self.source.bind_to_storage_buffer(0)
        self.target.bind_to_storage_buffer(1)
        self.program["count"].value = self.count
        self.program.run(*self.groups)

    def release(self) -> None:
        self.source.release()
        self.target.release()


def copy_bandwidth(ctx, nbytes: int, repeats: int = 5) -> tuple[float, str]:
    """(GB/s, timing method) of a vec4 buffer-to-buffer copy shader (bytes read + written per second),
    median of repeats."""
    copier = _Copier(ctx, nbytes)
    try:
        copier.run()  # warm up
        timings = [gpu_seconds(ctx, copier.run) for _ in range(repeats)]
        seconds = statistics.median(t for t, _ in timings)
        return (2 * copier.count * 16 / seconds / 1e9 if seconds > 0 else float("nan")), timings[0][1]
    finally:
        copier.release()


def queued_gpu_seconds(ctx, work, submit_seconds: float) -> float | None:
    """GPU seconds of ``work()`` (many dispatches) by one timer query, with all of it issued before
    the GPU reaches it: queued behind copies that keep the GPU busy for twice ``submit_seconds``,
    the host's time to issue it. So the figure is the GPU's alone, gaps between dispatches
    included, however slow the host (a query a pass instead adds a few microseconds to each).
    None where the copies themselves are not timed by queries (llvmpipe runs compute work as
    it is issued, so nothing queues behind it); ``work`` has then not run."""
    make_current(ctx)
    copier = _Copier(ctx, LEAD_COPY_BYTES)
    try:
        one_copy, method = gpu_seconds(ctx, copier.run)
        if method != TIMER_QUERY:
            return None
        for _ in range(max(1, math.ceil(2 * submit_seconds / max(one_copy, 1e-6)))):
            copier.run()
        query = ctx.query(time=True)
        with query:
            work()
        ctx.finish()
        return query.elapsed / 1e9
    finally:
        copier.release()


def fluid_fill(sim: Simulation) -> float:
    """Fraction of the fluid (not obstacle) cells that hold mass."""
    fluid = int((~sim.obstacles).sum())
    return sim.diagnostics()["filled_fraction"] * sim.cells / fluid


def fill(size: tuple[int, ...], ctx, max_seconds: float = FILL_SECONDS) -> Fill:
    """The thesis's experiment as the thesis ran it: the two-sources scene stepped until every
    fluid cell holds mass (FILL_TARGET of them), or until ``max_seconds`` of stepping have passed.
    The fill is looked at between batches of FILL_BATCH steps, never inside the step loop."""
    sim = build(resolve(THESIS_SCENES[len(size)]), size=size, ctx=ctx)
    try:
        start = time.perf_counter()
        fraction = fluid_fill(sim)
        while fraction < FILL_TARGET and time.perf_counter() - start < max_seconds:
            sim.step(FILL_BATCH)
            fraction = fluid_fill(sim)  # reads back, so the clock above sees the GPU's work done
        return Fill(sim.snapshot(), sim.step_count, time.perf_counter() - start, fraction)
    finally:
        sim.release()


def _simulation(case: str, size: tuple[int, ...], changes: dict, ctx, filled: Fill | None) -> Simulation:
    if case == "thesis":
        sim = Simulation.from_snapshot(filled.snapshot, ctx=ctx)
        if changes:
            sim.set_params(**changes)
        return sim
    sim = Simulation(*size[:2], size[2] if len(size) == 3 else None, ctx=ctx, **changes)
    rng = np.random.default_rng(0)
    sim.write(mass=rng.uniform(0.9, 1.1, sim.shape))  # every cell filled: the forces pass's worst case
    return sim


def _timed_steps(stepper, ctx) -> tuple[list[dict[str, float]], str]:
    """(GPU ms of each pass of :data:`TIMED_STEPS` consecutive steps, each pass in its own query;
    the timing method). A dispatch of several steps (the blocked pipeline's) is timed whole and
    shared out among them (its pass in ``passes()`` runs a single step)."""
    steps = STEPS_PER_DISPATCH.get(stepper.params.pipeline, 1) if isinstance(stepper, Simulation) else 1
    if steps > 1 and not stepper.emitters:
        passes = [(stepper.params.pipeline, lambda: stepper.step(steps))]
    else:
        passes, steps = stepper.passes(), 1
    times, method = pass_seconds(ctx, passes, TIMED_STEPS)
    return [{name: seconds * 1e3 / steps for name, seconds in step.items()} for step in times], method


def _warm_up(stepper, ctx) -> None:
    """:data:`WARM_UP_STEPS` steps, then batches twice as long until :data:`WARM_UP_SECONDS` have passed."""
    start, batch = time.perf_counter(), WARM_UP_STEPS
    stepper.step(batch)
    ctx.finish()
    while time.perf_counter() - start < WARM_UP_SECONDS:
        batch *= 2
        stepper.step(batch)
        ctx.finish()


def _wall_clock(stepper, ctx, steps: int) -> tuple[int, float, float]:
    """(steps, wall seconds, host seconds spent issuing them) of batches of ``steps`` steps,
    repeated until :data:`TIMED_SECONDS` have passed, so that one-off delays weigh little (on
    NVIDIA's driver a single batch of 100 small steps after the warm-up read about 16 ms more
    than the same steps in a longer run)."""
    total, issuing = 0, 0.0
    start = time.perf_counter()
    while True:
        before = time.perf_counter()
        stepper.step(steps)
        issuing += time.perf_counter() - before
        total += steps
        ctx.finish()
        seconds = time.perf_counter() - start
        if seconds >= TIMED_SECONDS:
            return total, seconds, issuing


def filled_after(stepper) -> float:
    """The share of cells holding mass in what ``stepper`` stepped: a Simulation, or a
    FragmentPipeline, which steps textures of its own."""
    if isinstance(stepper, FragmentPipeline):
        _, matter = stepper.read()
        return float((matter[..., 0] > 0.0).mean())
    return stepper.diagnostics()["filled_fraction"]


def measure(
    case: str,
    variant: str,
    size: tuple[int, ...],
    steps: int,
    ctx,
    copy_gbps: float,
    filled: Fill | None = None,
    fill_seconds: float = FILL_SECONDS,
) -> Result:
    """One (case, variant, size): ``size`` is (width, height) or (width, height, depth). The thesis
    case starts from ``filled`` (filled here if not given) with the variant's parameters applied
    to it; the full case from every cell holding mass."""
    if case == "thesis" and filled is None:
        filled = fill(size, ctx, fill_seconds)
    sim = _simulation(case, size, VARIANTS[variant], ctx, filled)
    stepper = FragmentPipeline(sim) if variant in FRAGMENT_VARIANTS else sim
    try:
        fill_fraction = filled.fraction if filled else fluid_fill(sim)
        _warm_up(stepper, ctx)
        timed_steps, seconds, issuing = _wall_clock(stepper, ctx, steps)
        timed, method = _timed_steps(stepper, ctx)
        gpu_ms = {name: statistics.median(t[name] for t in timed) for name in timed[0]}
        queued = None
        if method == TIMER_QUERY:
            queued = queued_gpu_seconds(ctx, lambda: stepper.step(steps), issuing / timed_steps * steps)
        # without it, the passes' own times (each on its own by the wall clock, on llvmpipe)
        gpu_ms_per_step = queued * 1e3 / steps if queued is not None else sum(gpu_ms.values())
        steps_per_second = timed_steps / seconds
        traffic = sim.bytes_per_cell_step()
        achieved = traffic * sim.cells * steps_per_second / 1e9
        gpu_bound = 1000.0 / gpu_ms_per_step if gpu_ms_per_step > 0 else float("nan")
        wall_ms_per_step = 1e3 / steps_per_second
        return Result(
            case=case,
            variant=variant,
            width=sim.width,
            height=sim.height,
            depth=sim.depth,
            steps=timed_steps,
            seconds=seconds,
            steps_per_second=steps_per_second,
            cells_per_second=sim.cells * steps_per_second,
            gpu_ms=gpu_ms,
            gpu_ms_per_step=gpu_ms_per_step,
            host_efficiency=steps_per_second / gpu_bound if math.isfinite(gpu_bound) else float("nan"),
            gpu_time_above_wall=gpu_ms_per_step > (1 + WALL_MARGIN) * wall_ms_per_step,
            bytes_per_cell_step=traffic,
            achieved_gbps=achieved,
            copy_gbps=copy_gbps,
            bandwidth_fraction=achieved / copy_gbps if copy_gbps > 0 else float("nan"),
            filled_fraction=filled_after(stepper),
            fill_steps=filled.steps if filled else 0,
            fill_seconds=filled.seconds if filled else 0.0,
            fill_fraction=fill_fraction,
            memory_bytes_per_cell=Simulation.memory_bytes_per_cell(sim.params),
        )
    finally:
        if stepper is not sim:
            stepper.release()
        sim.release()


def fits(size: tuple[int, ...], variant: str, info: dict) -> bool:
    """Whether the variant's buffers fit the device at this size: its largest buffer within the
    largest storage block, all of them within the memory (where the driver tells it)."""
    params = Params(**VARIANTS[variant], dim=len(size))
    cells = math.prod(size)
    if cells * motion_bytes(params.storage, params.dim) > info["max_storage_block_bytes"]:
        return False
    return not info["memory_bytes"] or cells * Simulation.memory_bytes_per_cell(params) <= info["memory_bytes"]


def run(
    sizes=DEFAULT_SIZES,
    steps: int = 200,
    cases=CASES,
    variants=("default",),
    ctx=None,
    progress=None,
    fill_seconds: float = FILL_SECONDS,
) -> dict:
    """Every (case, variant, size) that fits; returns the device, the copy bandwidth and the results.
    Sizes are (width, height) or, in 3D, (width, height, depth); variants that a dimension does not
    have are left out (:func:`jobs`). The thesis case fills each size once; every variant is timed
    from that filled state."""
    from ..gpu import get_context

    ctx = ctx or get_context()
    info = device_info(ctx)
    planned = jobs(sizes, cases, variants)
    runnable = [job for job in planned if fits(job[2], job[1], info)]
    skipped = sorted({job[2] for job in planned} - {job[2] for job in runnable}, key=math.prod)
    if not runnable:
        raise ValueError(
            f"sizes = {' '.join('x'.join(map(str, size)) for size in skipped)} is not allowed on "
            f"{info['renderer']}: no run fits its memory or its largest storage buffer"
        )
    largest = max((math.prod(size) for _, _, size in runnable), default=0)
    copy_bytes = min(info["max_storage_block_bytes"], max(largest * 16, 64 << 20))
    copy_gbps, timer = copy_bandwidth(ctx, copy_bytes)
    # Every size filled first, the smallest first: a size the thesis's scene does not fit fails
    # before any figure is measured (and lost).
    fills: dict[tuple[int, ...], Fill] = {}
    for size in sorted({size for case, _, size in runnable if case == "thesis"}, key=math.prod):
        try:
            fills[size] = fill(size, ctx, fill_seconds)
        except ValueError as error:
            raise ValueError(
                f"sizes = {'x'.join(map(str, size))} is not allowed for the thesis case: {error}"
            ) from None
    results = []
    for case, variant, size in runnable:
        filled = fills.get(size) if case == "thesis" else None
        results.append(measure(case, variant, size, steps, ctx, copy_gbps, filled).as_dict())
        if progress is not None:
            progress(1)
    return {
        "device": {k: info[k] for k in ("renderer", "vendor", "version", "software")},
        "gpu_timer": timer,
        "copy_gbps": copy_gbps,
        "copy_bytes": copy_bytes,
        "steps": steps,
        "fill_target": FILL_TARGET,
        "fill_seconds_cap": fill_seconds,
        "skipped_sizes": ["x".join(map(str, size)) for size in skipped],  # that no variant ran at
        "skipped_runs": [_name(job) for job in planned if job not in runnable],
        "largest_grid": max((sides_of(r) for r in results), key=math.prod, default=None),
        "results": results,
    }


def jobs(sizes, cases=CASES, variants=("default",)) -> list[tuple[str, str, tuple[int, ...]]]:
    """The (case, variant, size) runs: the fragment pipeline has no sources, so no thesis case."""
    return [
        (case, variant, size)
        for case in cases
        for variant in variants
        for size in sizes
        if runs_in(variant, len(size)) and (case == "full" or variant not in FRAGMENT_VARIANTS)
    ]


def _name(job) -> str:
    case, variant, size = job
    return f"{case} {variant} {'x'.join(map(str, size))}"


def sides_of(result: dict) -> tuple[int, ...]:
    """(width, height) or (width, height, depth) of a result (files of 2D runs may hold no depth)."""
    return (result["width"], result["height"]) + ((result["depth"],) if result.get("depth") else ())
