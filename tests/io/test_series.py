"""How a resumed run continues a series of frames or log rows, and when it says they stop short."""

import pytest

from reflow.io.series import resumed, stops_short


@pytest.mark.parametrize(
    "whens,now,every,inclusive,short",
    [
        ([10, 20, 30, 40], 40, 10, True, False),  # frames up to the checkpoint's step
        ([10, 20, 30], 35, 10, True, False),  # the next was due at 40, after it
        ([10, 20], 40, 10, True, True),  # the frames of 30 and 40 are missing
        ([0, 10, 20, 30], 40, 10, False, False),  # a log keeps the rows before the step it resumes at
        ([0, 10], 40, 10, False, True),
        ([10, 20, 30, 40, 50], 60, 25, True, False),  # a run resumed with a longer period, again resumed
        ([25, 50], 60, 10, True, False),  # ... or with a shorter one
        ([25], 1500, 25, True, True),  # a fresh run started over the outputs by mistake
        ([0], 300, 100, False, True),  # a log's one row at step 0: the resumed run's period
        ([0.7 * k for k in range(1, 4)], 0.7 * 4, 1 * 0.7, True, True),  # times, which round apart
        ([0.7 * k for k in range(1, 5)], 0.7 * 4, 1 * 0.7, True, False),
        ([], 100, 10, True, False),
    ],
)
def test_a_series_stops_short_where_its_next_one_was_due_before_the_resumed_step(whens, now, every, inclusive, short):
    assert stops_short(whens, now, every, inclusive=inclusive) is short


def test_a_resumed_series_numbers_on_from_its_last_frame_or_as_a_run_that_never_stopped():
    assert resumed({0: 10, 1: 20, 2: 30}, 30, 10, 3) == (3, False)
    assert resumed({0: 10, 1: 20}, 40, 10, 4) == (2, True)
    assert resumed({}, 40, 10, 4) == (4, False)
