"""numpy twins of the render shaders: their colour maps (:mod:`.colormap`) and the fields
derived from the state that they draw and :mod:`reflow.io.export` writes (:mod:`.fields`);
the uniforms that choose what the render shaders draw and how (:mod:`.shading`); and the orbit
camera of 3D pictures (:class:`Camera`)."""

from .camera import Camera

__all__ = ["Camera"]
