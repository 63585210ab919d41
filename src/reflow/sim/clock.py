"""The step count and simulated time, which must not depend on how the steps were split into calls."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .checks import fail, in_range, integer

MAX_STEPS = 2**62  # the largest step count, which checkpoints keep as an int64


@dataclass(frozen=True)
class Clock:
    """The time of a step: the time and step of the origin (where ``dt`` last changed, or the
    time or step count were set) plus the steps since, times ``dt``. Adding ``n * dt`` a call
    instead rounds differently for 10 steps and 7 + 3, so a run resumed from a checkpoint would
    log other times than the run that never stopped."""

    origin_time: float = 0.0
    origin_step: int = 0

    def time(self, step: int, dt: float) -> float:
        return self.origin_time + (step - self.origin_step) * dt


def restored_clock(time, step: int, origin, dt: float) -> Clock:
    """The clock of a checkpoint's ``time``, ``step`` and ``time_origin`` (``[time, step]``; None in
    files written before it was kept), refused with the field that does not agree."""
    time = in_range("time", time, 0.0, math.inf)
    if origin is None:
        return Clock(time, step)
    if not isinstance(origin, (list, tuple)) or len(origin) != 2:
        raise fail("time_origin", origin, "expected [time, step] of the clock's origin")
    clock = Clock(in_range("time_origin[0]", origin[0], 0.0, math.inf), integer("time_origin[1]", origin[1], 0, step))
    if clock.time(step, dt) != time:
        raise fail(
            "time", time, f"expected {clock.time(step, dt)!r}, the time of step {step} from time_origin {origin}"
        )
    return clock


class Clocked:
    """``step_count`` and ``time`` of a simulation that has ``_params.dt``: either may be set (on
    every rank alike, for a distributed one), and keeps the other; :meth:`_advance` counts steps,
    :meth:`_dt_changes` is called before ``dt`` does."""

    _steps = 0
    _clock = Clock()

    @property
    def step_count(self) -> int:
        return self._steps

    @step_count.setter
    def step_count(self, value: int) -> None:
        value = integer("step_count", value, 0, MAX_STEPS)
        self._clock, self._steps = Clock(self.time, value), value

    @property
    def time(self) -> float:
        """The simulated time: the steps since the origin of its :class:`Clock`, times ``dt``."""
        return self._clock.time(self._steps, self._params.dt)

    @time.setter
    def time(self, value: float) -> None:
        self._clock = Clock(in_range("time", value, 0.0, math.inf), self._steps)

    def _checked_steps(self, n) -> int:
        """``n`` of ``step(n)``: a whole number >= 0 that keeps :attr:`step_count` within MAX_STEPS."""
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 0 <= n <= MAX_STEPS - self._steps:
            raise fail(
                "n", n, f"expected an integer number of steps from 0 to {MAX_STEPS - self._steps} (step_count <= 2**62)"
            )
        return int(n)

    def _advance(self, steps: int) -> None:
        self._steps += steps

    def _dt_changes(self) -> None:
        self._clock = Clock(self.time, self._steps)
