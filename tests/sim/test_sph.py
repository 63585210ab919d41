"""The SPH kernels of ``shaders/include/sph.glsl``, evaluated alone on the GPU against their numpy
twins in ``reflow.sim.reference``."""

import warnings
from importlib import resources

import numpy as np
import pytest

import reflow
from reflow.gpu import get_context
from reflow.gpu.shaders import GLSL_VERSION
from reflow.sim import reference

EVALUATE_EQUATION_OF_STATE = """
layout(local_size_x = 64) in;
layout(std430, binding = 0) buffer Values { float values[]; };
void main() {
    uint i = gl_GlobalInvocationID.x;
    values[i] = equation_of_state(values[i]);
}
"""


def gpu_equation_of_state(rho: np.ndarray, params: reflow.Params) -> np.ndarray:
    """``equation_of_state`` of sph.glsl on every value of ``rho`` (float32, a multiple of 64)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a stiff equation of state is warned of; only its values matter here
        sim = reflow.Simulation(8, 8, params)
    defines = {**sim.shader_defines(), "PICTURE_PASS": 1}  # grid.glsl without the passes' work-group
    shaders = resources.files("reflow").joinpath("shaders", "include")
    source = "\n".join(
        [GLSL_VERSION, *(f"#define {k} {v}" for k, v in defines.items())]
        + [shaders.joinpath(name).read_text(encoding="utf-8") for name in ("grid.glsl", "sph.glsl")]
        + [EVALUATE_EQUATION_OF_STATE]
    )
    ctx = get_context()
    program = ctx.compute_shader(source)
    uniforms = sim.uniform_values()
    for name in ("rest_density", "stiffness", "exponent", "max_pressure"):
        program[name].value = uniforms[name]
    values = ctx.buffer(rho.astype(np.float32).tobytes())
    values.bind_to_storage_buffer(0)
    program.run(rho.size // 64)
    out = np.frombuffer(values.read(), np.float32)
    values.release()
    program.release()
    sim.release()
    return out


RHO = np.random.default_rng(7).uniform(0.5, 2.0, 4096).astype(np.float32)


def test_a_linear_equation_of_state_is_exact():
    """λ = 1: ``k (ρ/ρ0 - 1)`` with ρ0 = 1 is exact in float32 (ρ - 1 is, for ρ in [0.5, 2]), and
    so must the shader's be: a ``pow(ratio, 1.0)`` is not on llvmpipe (up to 2.6e-7 of the ratio)."""
    params = reflow.Params(stiffness=0.25, exponent=1.0, negative_pressure="keep")
    np.testing.assert_array_equal(gpu_equation_of_state(RHO, params), np.float32(0.25) * (RHO - np.float32(1.0)))


def test_pressure_is_capped_inside_float32():
    """The stiffest equation of state allowed, on the lightest fluid: ``k (rho/rho0)^10`` would
    overflow float32 and its stencil sums break the step's mirror symmetry."""
    params = reflow.Params(rest_density=1e-6, stiffness=1e6, exponent=10.0, negative_pressure="keep")
    rho = np.geomspace(1e-7, 1e3, 64 * 16).astype(np.float32)
    found = gpu_equation_of_state(rho, params)
    expected = reference.equation_of_state(rho.astype(np.float64), params)
    np.testing.assert_allclose(
        found, expected, rtol=2e-6, atol=1e-6 * params.stiffness
    )  # k (r^10 - 1) cancels near r = 1
    assert found.max() == np.float32(reference.max_pressure(params)) == np.float32(1e18)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the speed of sound is far beyond the step
        sim = reflow.Simulation(8, 8, params)
    mass = np.zeros((8, 8))
    mass[2:6, 1:7] = 0.5  # half a million rest densities
    sim.write(mass=mass)
    sim.step(5)
    state = sim.read()
    np.testing.assert_array_equal(state["mass"], state["mass"][:, ::-1])
    assert sim.momentum()[0] == 0.0


@pytest.mark.parametrize("exponent", [7.0, 2.5])
def test_the_equation_of_state_matches_the_reference(exponent):
    params = reflow.Params(stiffness=0.25, exponent=exponent, negative_pressure="keep")
    expected = reference.equation_of_state(RHO.astype(np.float64), params)
    np.testing.assert_allclose(gpu_equation_of_state(RHO, params), expected, rtol=2e-6, atol=1e-7)
