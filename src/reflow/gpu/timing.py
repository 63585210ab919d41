"""GPU time of pieces of work: GL timer queries (GL_TIME_ELAPSED), or, where the renderer's
queries report nothing (Mesa's llvmpipe), the wall clock around the work and a glFinish."""

from __future__ import annotations

import time

TIMER_QUERY = "GL_TIME_ELAPSED"
WALL_CLOCK = "wall clock to glFinish"


def _query_and_wall(ctx, work) -> tuple[float, float]:
    """(timer query's seconds, wall-clock seconds) of ``work()``, the GPU idle before and after."""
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
    if elapsed > 1e-6 or wall < 1e-4:
        return elapsed, TIMER_QUERY
    return wall, WALL_CLOCK


#: Whether a context's timer queries report GPU time, learnt from its first timed step.
_has_timer_queries: dict = {}


def pass_seconds(ctx, passes, steps: int) -> tuple[list[dict[str, float]], str]:
    """(per step, a dict of each pass's GPU seconds; method) over ``steps`` consecutive steps of
    ``passes``, (name, run) pairs; each pass runs exactly ``steps`` times. With timer queries the
    passes run back to back as in the step loop, each in its own query, with no wait between
    them: a pass timed on its own, after a glFinish, can read many times its in-stream time on
    NVIDIA's driver (the 3D reintegration pass: 7 to 14 times). Without them, and in a context's
    first timed step (which finds out whether they work), each pass is timed on its own."""
    times = []
    if ctx not in _has_timer_queries and steps > 0:
        measured = {name: _query_and_wall(ctx, run) for name, run in passes}
        _has_timer_queries[ctx] = any(elapsed > 0 for elapsed, _ in measured.values())
        times.append({name: pair[0 if _has_timer_queries[ctx] else 1] for name, pair in measured.items()})
        steps -= 1
    if _has_timer_queries.get(ctx):
        queries = [[ctx.query(time=True) for _ in passes] for _ in range(steps)]
        for step in queries:  # all issued before the first result is read
            for query, (_, run) in zip(step, passes):
                with query:
                    run()
        times += [{name: query.elapsed / 1e9 for query, (name, _) in zip(step, passes)} for step in queries]
    else:
        times += [{name: _query_and_wall(ctx, run)[1] for name, run in passes} for _ in range(steps)]
    return times, TIMER_QUERY if _has_timer_queries.get(ctx) else WALL_CLOCK
