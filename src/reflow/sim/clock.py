"""The simulated time, which must not depend on how the steps were split into calls."""

from __future__ import annotations


class Clock:
    """The time of a step: the time and step at which ``dt`` last changed (the origin) plus the
    steps since, times ``dt``. Adding ``n * dt`` a call instead rounds differently for 10 steps
    and 7 + 3, so a run resumed from a checkpoint would log other times than the run that never
    stopped."""

    def __init__(self, time: float = 0.0, step: int = 0):
        self.origin = (float(time), int(step))

    def time(self, step: int, dt: float) -> float:
        time, start = self.origin
        return time + (step - start) * dt

    def restart(self, step: int, dt: float) -> None:
        """Make the time of ``step`` the origin: called before ``dt`` changes."""
        self.origin = (self.time(step, dt), step)
