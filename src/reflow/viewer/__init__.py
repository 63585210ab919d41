"""The interactive viewer (``reflow view``): a GLFW window that steps a simulation and draws it
straight from the GPU, with mouse tools, keys and a Dear ImGui panel.

- :mod:`.app`: :class:`Viewer`, the window's loop;
- :mod:`.controls`: the input mapping, pure functions (no window needed);
- :mod:`.panel`: the live panel;
- :mod:`.window`: opening the window and its OpenGL context.

Needs the ``viewer`` extra (``pip install 'reflow[viewer]'``); nothing here is imported by
:mod:`reflow` itself, and GLFW and imgui-bundle are imported only when a window opens.
"""

from .window import NoDisplayError, ViewerUnavailableError


def __getattr__(name):
    if name in ("Viewer", "scene_for"):
        from . import app

        return getattr(app, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["NoDisplayError", "Viewer", "ViewerUnavailableError", "scene_for"]
