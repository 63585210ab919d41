"""Numbered series of outputs (frames, a log's rows) and how a resumed run continues them."""

from __future__ import annotations

import re
from pathlib import Path

from ..sim.clock import MAX_STEPS

MAX_FRAME = MAX_STEPS  # the largest frame number (a step count's bound)


def frame_number(name: str, suffix: str) -> int:
    """The number of a frame's file name (``frame_00012.vti``: 12, ``frame_123456.vti``: 123456), or -1."""
    found = re.fullmatch(r"frame_(\d+)" + re.escape(suffix), name)
    return int(found[1]) if found else -1


def remove_later_frames(folder: Path, suffix: str, number: int) -> None:
    """Remove the frames ``frame_<n><suffix>`` of ``folder`` after frame ``number``: once a run has
    written its first frame there, the later ones are an earlier run's (or an abandoned future of a
    resumed one), and a sequence that mixed them would play another run's ending."""
    for path in folder.glob(f"frame_*{suffix}"):
        if frame_number(path.name, suffix) > number and path.is_file():
            path.unlink(missing_ok=True)


def resumed(earlier: dict[int, float], now: float, every: float, none: int) -> tuple[int, bool]:
    """How a run resumed at ``now`` (a step, or a time where ``earlier`` holds times) continues a
    series of frames written ``every`` steps (or that time) apart, of which ``earlier`` are those
    of ``now`` or before (number -> step or time): the number of its first frame, one past their
    last (with none, ``none``: the number it would have in a run that never stopped), and whether
    they stop short of ``now`` (:func:`stops_short`)."""
    if not earlier:
        return none, False
    whens = [earlier[number] for number in sorted(earlier)]
    return max(earlier) + 1, stops_short(whens, now, every, inclusive=True)


def stops_short(whens: list[float], now: float, every: float, *, inclusive: bool) -> bool:
    """Whether a series of outputs written at ``whens`` (steps or times, in order), one a period,
    stops short of ``now``: its next one, a period after its last, was due before ``now``, or at it
    with ``inclusive`` (frames are kept up to a resumed run's step, a log's rows before it). The
    period is the larger of its last two's gap (with one, its own: a run from 0) and ``every``,
    the resumed run's, so that a run that changed its period is not taken for one that stopped."""
    if not whens:
        return False
    gap = whens[-1] - whens[-2] if len(whens) > 1 else whens[-1]
    due, slack = whens[-1] + max(gap, every), 1e-9 * abs(now)  # times that are sums round apart
    return due <= now + slack if inclusive else due < now - slack
