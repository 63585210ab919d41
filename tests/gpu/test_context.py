"""The GPU context and shader loading."""

import pytest

from reflow.gpu import context, get_context
from reflow.gpu.shaders import load_source
from reflow.sim.capacity import device_info


def test_context_is_gl43_and_described():
    ctx = get_context()
    assert ctx.version_code >= 430
    info = device_info(ctx)
    assert info["renderer"] == ctx.info["GL_RENDERER"]
    assert info["software"] == context.is_software(info["renderer"])
    width, height = info["largest_grid"]
    assert width * height <= info["largest_cells"] and width > 0
    edge = info["largest_volume"][0]
    assert edge**3 <= info["largest_voxels"] < (edge + 1) ** 3


def test_software_renderers_are_recognised():
    assert context.is_software("llvmpipe (LLVM 15.0.6, 256 bits)")
    assert not context.is_software("NVIDIA H100 80GB HBM3/PCIe/SSE2")


def test_bad_device_index(monkeypatch):
    monkeypatch.setenv("REFLOW_DEVICE", "gpu0")
    with pytest.raises(context.GLUnavailableError, match="REFLOW_DEVICE"):
        context.create_context()
    monkeypatch.setenv("REFLOW_DEVICE", "99")
    with pytest.raises(context.GLUnavailableError, match="EGL device 99.*OpenGL 4.3"):
        context.create_context()
    monkeypatch.setenv("REFLOW_DEVICE", "99,0")  # the ranks' list: a process alone takes the first
    with pytest.raises(context.GLUnavailableError, match="EGL device 99"):
        context.create_context()
    monkeypatch.setenv("REFLOW_DEVICE", "0,x")
    with pytest.raises(context.GLUnavailableError, match=r"REFLOW_DEVICE = '0,x' is not allowed: expected EGL"):
        context.create_context()


def test_includes_are_expanded_once():
    source = load_source("forces.glsl", {"STENCIL_RADIUS": 1})
    assert source.startswith("#version 430")
    assert "#include" not in source
    assert source.count("uint cell_index(ivecD cell)") == 1
    assert "#define STENCIL_RADIUS 1" in source


def test_contexts_of_one_thread_take_turns():
    """A context made in a thread becomes its current one; each simulation makes its own current
    again before its work, so two on different contexts step as they would alone."""
    import numpy as np

    import reflow
    from reflow.gpu.shaders import forget

    mass = np.zeros((16, 16))
    mass[4:12, 4:12] = 1.0
    first = reflow.Simulation(16, 16, gravity=(0.0, -0.01))
    first.write(mass=mass)
    other = context.create_context()
    try:
        second = reflow.Simulation(16, 16, gravity=(0.0, -0.01), ctx=other)
        second.write(mass=0.5 * mass)
        for _ in range(10):
            first.step()
            second.step()
        alone = [reflow.Simulation(16, 16, gravity=(0.0, -0.01)) for _ in range(2)]
        for sim, scale in zip(alone, (1.0, 0.5)):
            sim.write(mass=scale * mass)
            sim.step(10)
        for sim, reference in zip((first, second), alone):
            for key, value in reference.read().items():
                np.testing.assert_array_equal(sim.read()[key], value, err_msg=key)
        passes = first.passes()
        second.read()  # the other context current: each pass makes its own current again
        for _, run in passes:
            run()
        alone[0].step(1)
        np.testing.assert_array_equal(first.read()["mass"], alone[0].read()["mass"])
        second.release()
    finally:
        forget(other)
        other.release()
    first.step()  # the thread's own context is made current again after the other is gone
    assert abs(first.total_mass() - mass.sum()) < 1e-5 * mass.sum()


def test_a_released_thread_context_is_made_again():
    """In a thread of its own, whose context no other test shares."""
    import threading

    import reflow

    seen = {}

    def worker():
        released = get_context()
        released.release()
        sim = reflow.Simulation(8, 8)  # on a new one
        sim.step(1)
        seen["new"] = sim.ctx is get_context() is not released
        sim.release()
        get_context().release()

    thread = threading.Thread(target=worker)
    thread.start()
    thread.join()
    assert seen["new"]
