"""Loading the ``.glsl`` files of ``reflow/shaders``: ``#include`` and ``#define`` injection.

Programs are compiled once per (context, file, defines) and cached: never inside
the step loop.
"""

from __future__ import annotations

import re
from importlib import resources

import moderngl

from .context import make_current

GLSL_VERSION = "#version 430 core"
_INCLUDE = re.compile(r'^\s*#include\s+"([^"]+)"\s*$', re.MULTILINE)
MIN_GROUPS_PER_AXIS = 65535  # GL_MAX_COMPUTE_WORK_GROUP_COUNT is at least this on every axis
_cache: dict[tuple, moderngl.ComputeShader | moderngl.Program] = {}


def _read(name: str) -> str:
    return resources.files("reflow").joinpath("shaders", name).read_text(encoding="utf-8")


def load_source(name: str, defines: dict[str, object] | None = None) -> str:
    """The full source of shader ``name``: version line, defines, then the file with its
    includes expanded (each include once)."""
    seen: set[str] = set()

    def expand(file: str) -> str:
        if file in seen:
            return ""
        seen.add(file)
        text = _read(file)
        return _INCLUDE.sub(lambda m: expand(m.group(1)), text)

    header = [GLSL_VERSION]
    for key, value in (defines or {}).items():
        header.append(f"#define {key} {value}")
    return "\n".join(header) + "\n" + expand(name)


def compute_program(
    ctx: moderngl.Context, name: str, defines: dict[str, object] | None = None
) -> moderngl.ComputeShader:
    """The compiled compute shader ``name`` with ``defines``."""
    make_current(ctx)  # compiled on ``ctx``, and cached under it
    key = (ctx, name, tuple(sorted((defines or {}).items())))
    program = _cache.get(key)
    if program is None:
        source = load_source(name, defines)
        try:
            program = ctx.compute_shader(source)
        except Exception as error:
            raise RuntimeError(f"shader {name} failed to compile on {ctx.info['GL_RENDERER']}:\n{error}") from error
        _cache[key] = program
    return program


def draw_program(
    ctx: moderngl.Context, vertex: str, fragment: str, defines: dict[str, object] | None = None
) -> moderngl.Program:
    """The linked vertex + fragment program of shader files ``vertex`` and ``fragment``, both with ``defines``."""
    make_current(ctx)
    key = (ctx, vertex, fragment, tuple(sorted((defines or {}).items())))
    program = _cache.get(key)
    if program is None:
        try:
            program = ctx.program(
                vertex_shader=load_source(vertex, defines), fragment_shader=load_source(fragment, defines)
            )
        except Exception as error:
            raise RuntimeError(
                f"shaders {vertex} + {fragment} failed to build on {ctx.info['GL_RENDERER']}:\n{error}"
            ) from error
        _cache[key] = program
    return program


def linear_groups(count: int) -> tuple[int, int, int]:
    """A dispatch of ``count`` work-groups in rows of at most 65 535, the least maximum count
    along an axis that GL allows; the shader numbers them ``x + y * gl_NumWorkGroups.x`` and
    skips those past ``count``."""
    across = min(count, MIN_GROUPS_PER_AXIS)
    return across, -(-count // across), 1


def set_uniforms(programs, values: dict[str, object]) -> None:
    """Give every program the values of the uniforms it has (the compiler drops unused ones)."""
    for program in programs:
        for name, value in values.items():
            if name in program:
                program[name].value = value


def forget(ctx: moderngl.Context) -> None:
    """Drop the cached programs of ``ctx`` (before releasing a context that is not a thread's own, get_context's)."""
    for key in [key for key in _cache if key[0] is ctx]:
        del _cache[key]
