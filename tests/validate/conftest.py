"""Each validation case runs once a test session at its small size; the tests share the results."""

import pytest

from reflow import validate

_RESULTS = {}


@pytest.fixture(scope="session")
def small():
    """``small(name)``: the Result of the case ``name`` at the small size, run once."""

    def get(name):
        if name not in _RESULTS:
            _RESULTS[name] = validate.run(name, "small")
        return _RESULTS[name]

    return get
