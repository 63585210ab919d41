"""The thesis's pipeline, as a benchmark variant: the very same step (shaders/include/step.glsl)
run as fragment passes that render into RGBA32F textures, ping-ponged between two pairs.

It steps a copy of a Simulation's state (without sources) and gives it back for checking;
it exists to measure compute passes against fragment passes, not to be used instead.
"""

from __future__ import annotations

import numpy as np

from ..gpu.context import make_current
from ..gpu.shaders import draw_program, set_uniforms
from ..sim import Simulation


class FragmentPipeline:
    def __init__(self, sim: Simulation):
        if sim.params.storage != "fp32":
            raise ValueError(
                f"storage = {sim.params.storage!r} is not allowed: the fragment pipeline keeps fp32 textures"
            )
        sim._require_live()  # its context current: the pipeline's textures and programs are made on it
        self.sim, self.ctx = sim, sim.ctx
        width, height = sim.width, sim.height
        defines = {
            **sim.shader_defines(),
            "FRAGMENT_PASS": 1,
            "STORAGE_TEXTURES": 1,
            "STORAGE_PACKED": 0,
            "FORCE_FIELD": 0,
        }
        kernel = sim.params.density_estimator == "kernel"
        names = (["density"] if kernel else []) + ["forces", "reintegrate"]
        self.programs = {name: draw_program(self.ctx, "fullscreen.glsl", f"{name}.glsl", defines) for name in names}
        textures = {"motion_texture": 0, "matter_texture": 1, "density_texture": 2}  # texture units
        set_uniforms(self.programs.values(), {**sim.uniform_values(), **textures})

        def texture(components=4):
            t = self.ctx.texture((width, height), components, dtype="f4")
            t.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
            return t

        self.motion = [texture(), texture()]
        self.matter = [texture(), texture()]
        self.density = texture(1)
        motion, matter = sim._read_raw()
        self.motion[0].write(np.ascontiguousarray(motion).tobytes())
        self.matter[0].write(np.ascontiguousarray(matter).tobytes())
        # motion[0] holds the state and motion[1] the forces pass's output; matter[now] the state
        self.now = 0
        fbo = self.ctx.framebuffer
        self.density_target = fbo(color_attachments=[self.density])
        self.forces_target = fbo(color_attachments=[self.motion[1]])
        self.reintegrate_target = [fbo(color_attachments=[self.motion[0], self.matter[1 - i]]) for i in range(2)]
        self.arrays = {name: self.ctx.vertex_array(program, []) for name, program in self.programs.items()}

    def _draw(self, name: str, target, motion, matter):
        motion.use(0)
        matter.use(1)
        self.density.use(2)
        target.use()
        self.arrays[name].render(mode=self.ctx.TRIANGLES, vertices=3)

    def _density(self):
        self._draw("density", self.density_target, self.motion[0], self.matter[self.now])

    def _forces(self):
        self._draw("forces", self.forces_target, self.motion[0], self.matter[self.now])

    def _reintegrate(self):
        self._draw("reintegrate", self.reintegrate_target[self.now], self.motion[1], self.matter[self.now])
        self.now = 1 - self.now

    def passes(self):
        """(name, run) of the passes of one step, as Simulation.passes()."""
        self.sim._require_live()
        self.sim._solid_buffer.bind_to_storage_buffer(4)
        steps = [("forces", self._forces), ("reintegrate", self._reintegrate)]
        return ([("density", self._density)] if "density" in self.programs else []) + steps

    def step(self, n: int = 1) -> None:
        runs = [run for _, run in self.passes()]
        for _ in range(n):
            for run in runs:
                run()

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """(motion, matter) as (H, W, 4) float32 arrays."""
        self.sim._require_live()
        shape = (self.sim.height, self.sim.width, 4)
        motion = np.frombuffer(self.motion[0].read(), np.float32).reshape(shape)
        matter = np.frombuffer(self.matter[self.now].read(), np.float32).reshape(shape)
        return motion, matter

    def release(self) -> None:
        make_current(self.ctx)  # its own textures: also after the simulation was released
        targets = (self.density_target, self.forces_target, *self.reintegrate_target)
        for thing in (*self.arrays.values(), *targets, *self.motion, *self.matter, self.density):
            thing.release()
