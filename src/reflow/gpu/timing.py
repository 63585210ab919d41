"""GPU time of pieces of work: GL timer queries (GL_TIME_ELAPSED), or, where the renderer's
queries report nothing (Mesa's llvmpipe), the wall clock around the work and a glFinish."""

from __future__ import annotations

import time

from .context import make_current

TIMER_QUERY = "GL_TIME_ELAPSED"
WALL_CLOCK = "wall clock to glFinish"


def _query_and_wall(ctx, work) -> tuple[float, float]:
    """(timer query's seconds, wall-clock seconds) of ``work()``, the GPU idle before and after."""
    make_current(ctx)
    ctx.finish()
    query = ctx.query(time=True)
    start = time.perf_counter()
    with query:
        work()
    ctx.finish()
    return query.elapsed / 1e9, time.perf_counter() - start


def gpu_seconds(ctx, work) -> tuple[float, str]:
    """(seconds, method) of ``work()`` on ``ctx``'s GPU, on its own: the GPU idle before and after."""
    elapsed, wall = _query_and_wall(ctx, work)
    return (elapsed, TIMER_QUERY) if _reports(elapsed, wall) else (wall, WALL_CLOCK)


SHORTEST_DISPATCH = 1e-6  # seconds: no GPU runs a dispatch in less


def _reports(elapsed: float, wall: float) -> bool:
    """Whether a timer query's result is GPU time, the work run alone between two glFinish: not
    where it is a hundredth of the wall clock or less, nor under a microsecond. Mesa's llvmpipe
    answers 1 ns for compute work, and now and then a few microseconds (for a 64 MiB copy that
    took 35 ms); its fragment passes it does time."""
    return elapsed > max(0.01 * wall, SHORTEST_DISPATCH)


#: Whether timer queries time a kind of work (a context and the passes' functions), learnt from
#: its first timed step: llvmpipe times its fragment passes but not its compute passes.
_queries_time: dict[tuple, bool] = {}


def pass_seconds(ctx, passes, steps: int) -> tuple[list[dict[str, float]], str]:
    """(per step, a dict of each pass's GPU seconds; method) over ``steps`` consecutive steps of
    ``passes``, (name, run) pairs; each pass runs exactly ``steps`` times. With timer queries the
    passes run back to back as in the step loop, each in its own query, with no wait between
    them: a pass timed on its own, after a glFinish, can read many times its in-stream time on
    NVIDIA's driver (the 3D reintegration pass: 7 to 14 times). Without them, and in the first
    step of a kind of work (which finds out whether the queries time it), each pass is timed on
    its own."""
    make_current(ctx)
    kind = (ctx, tuple(getattr(run, "__qualname__", type(run).__name__) for _, run in passes))
    times = []
    if kind not in _queries_time and steps > 0:
        measured = {name: _query_and_wall(ctx, run) for name, run in passes}
        _queries_time[kind] = all(_reports(*pair) for pair in measured.values())
        times.append({name: pair[0 if _queries_time[kind] else 1] for name, pair in measured.items()})
        steps -= 1
    queries = _queries_time.get(kind, True)
    if queries:
        issued = [[ctx.query(time=True) for _ in passes] for _ in range(steps)]
        for step in issued:  # all issued before the first result is read
            for query, (_, run) in zip(step, passes):
                with query:
                    run()
        times += [{name: query.elapsed / 1e9 for query, (name, _) in zip(step, passes)} for step in issued]
    else:
        times += [{name: _query_and_wall(ctx, run)[1] for name, run in passes} for _ in range(steps)]
    return times, TIMER_QUERY if queries else WALL_CLOCK
