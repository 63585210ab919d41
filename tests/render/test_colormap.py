"""The colour maps: the shader's against the numpy twin."""

import re

import numpy as np
import pytest

import reflow
from reflow.render.colormap import COLORMAP_NAMES, COLORMAPS, colormap, glsl_samples


def test_twin_interpolates_the_samples():
    for name, samples in COLORMAPS.items():
        samples = np.array(samples)
        np.testing.assert_allclose(colormap(name, np.linspace(0, 1, 9)), samples)
        np.testing.assert_allclose(colormap(name, [-3.0, 7.0]), samples[[0, -1]])  # clamped
        np.testing.assert_allclose(colormap(name, 1 / 16), (samples[0] + samples[1]) / 2)


def test_glsl_samples_hold_every_map_in_order():
    numbers = [float(x) for x in re.findall(r"vec3\(([^()]*)\)", glsl_samples()) for x in x.split(",")]
    np.testing.assert_array_equal(np.reshape(numbers, (-1, 3)), np.concatenate([COLORMAPS[n] for n in COLORMAP_NAMES]))


@pytest.mark.parametrize("name", COLORMAP_NAMES)
def test_shader_draws_the_twin(name):
    """A ramp of densities through the whole map, and past both ends (a cell's drawn density is its
    mass times the lattice density: fluid at rest, Params.rest_mass a cell, draws at rest_density)."""
    sim = reflow.Simulation(70, 3)
    ramp = np.linspace(0.01, 2.4, 70)
    sim.write(mass=np.tile(ramp / sim.params.lattice_density, (3, 1)))
    image = sim.render("density", colormap=name, scale=2.0)
    expected = np.round(colormap(name, ramp / 2.0) * 255)
    assert np.abs(image[1].astype(float) - expected).max() <= 1
    assert np.array_equal(sim.render("density", colormap=name), image)  # the default scale: 2 rest densities


def test_an_unknown_map_is_named_and_nan_is_the_low_end():
    with pytest.raises(ValueError, match=r"colormap = 'jet' is not allowed: choose one of 'inferno'"):
        colormap("jet", 0.5)
    np.testing.assert_array_equal(colormap("inferno", np.nan), colormap("inferno", 0.0))
