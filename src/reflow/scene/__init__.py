"""Scenes: ready-made set-ups of a simulation."""

from .builtin import two_sources

__all__ = ["two_sources"]
