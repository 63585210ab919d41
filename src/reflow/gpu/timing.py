"""GPU time of a piece of work: GL timer queries (GL_TIME_ELAPSED), or, where the renderer's
queries report nothing (Mesa's llvmpipe), the wall clock around the work and a glFinish."""

from __future__ import annotations

import time

TIMER_QUERY = "GL_TIME_ELAPSED"
WALL_CLOCK = "wall clock to glFinish"


def gpu_seconds(ctx, work) -> tuple[float, str]:
    """(seconds, method) of ``work()`` on ``ctx``'s GPU."""
    ctx.finish()
    query = ctx.query(time=True)
    start = time.perf_counter()
    with query:
        work()
    ctx.finish()
    wall = time.perf_counter() - start
    elapsed = query.elapsed / 1e9
    if elapsed > 1e-6 or wall < 1e-4:
        return elapsed, TIMER_QUERY
    return wall, WALL_CLOCK
