"""The ``reflow`` command line."""

from .main import main

__all__ = ["main"]
