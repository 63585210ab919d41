"""The packed layout's host twin: packing round-trips, and switching layouts keeps the state."""

import numpy as np
import pytest

import reflow
from reflow.sim import storage
from tests.conftest import random_state


def test_pack_unpack_round_trips_the_words(rng):
    motion = np.concatenate([rng.uniform(-0.5, 0.5, (8, 9, 2)), rng.uniform(-1.0, 1.0, (8, 9, 2))], axis=-1)
    matter = np.concatenate([rng.uniform(0, 3, (8, 9, 1)), rng.random((8, 9, 3))], axis=-1)
    solid = rng.random((8, 9)) < 0.3
    words = storage.pack(motion, matter, solid, scale=1.0)
    again = storage.pack(*storage.unpack(words, 1.0), solid, 1.0)
    assert np.array_equal(words, again)
    decoded_motion, decoded_matter = storage.unpack(words, 1.0)
    np.testing.assert_allclose(decoded_motion, motion, atol=1 / 32767)
    np.testing.assert_array_equal(decoded_matter[..., 0], matter[..., 0].astype(np.float32))  # mass is exact
    np.testing.assert_allclose(decoded_matter[..., 1:], matter[..., 1:], atol=0.5 / 1023)
    assert np.array_equal((words[..., 3] & storage.SOLID_FLAG) != 0, solid)


def test_switching_storage_and_pipeline_keeps_the_state(rng):
    sim = reflow.Simulation(24, 20)
    random_state(sim, rng)
    before = sim.read()
    for changes in (
        {"storage": "packed"},
        {"pipeline": "fused"},
        {"dt": 0.5},
        {"storage": "fp32", "pipeline": "separate"},
    ):
        sim.set_params(**changes)
        now = sim.read()
        np.testing.assert_array_equal(now["mass"], before["mass"])
        np.testing.assert_allclose(now["velocity"], before["velocity"], atol=2e-4)
        np.testing.assert_allclose(now["colour"], before["colour"], atol=1e-3)


@pytest.mark.parametrize(
    "params,expected",
    [
        ({}, 72),
        ({"pipeline": "fused"}, 68),
        ({"storage": "packed"}, 36),
        ({"storage": "packed", "pipeline": "fused"}, 32),
        ({"storage": "packed", "pipeline": "streamed"}, 32),
    ],
)
def test_memory_per_cell(params, expected):
    assert reflow.Simulation.memory_bytes_per_cell(reflow.Params(**params)) == expected
