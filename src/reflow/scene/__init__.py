"""Scenes: a TOML file (or a built-in name) describing a whole simulation."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from ..io.atomic import shortened, unusable_name
from .build import build
from .schema import Scene, SceneError, load_scene, parse_scene

__all__ = ["Scene", "SceneError", "build", "builtin_scenes", "load_scene", "parse_scene", "resolve"]

_BUILTINS = resources.files(__name__).joinpath("builtins")


def builtin_scenes() -> dict[str, str]:
    """Name -> one-line description (the file's first comment) of every built-in scene."""
    scenes = {}
    for entry in sorted(_BUILTINS.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            first = entry.read_text(encoding="utf-8").splitlines()[0]
            scenes[entry.name[: -len(".toml")]] = first.lstrip("# ").strip()
    return scenes


def resolve(name_or_path: str | Path) -> Scene:
    """A scene file, or a built-in scene by name."""
    text = str(name_or_path)
    if not text.strip():
        raise SceneError(
            f"scene = {text!r} is not allowed: give a scene file or a built-in scene ({', '.join(builtin_scenes())})"
        )
    if text in builtin_scenes():  # named by its name in messages, not by its file inside the package
        path = Path(str(_BUILTINS.joinpath(f"{text}.toml")))
        return parse_scene(path.read_text(encoding="utf-8"), text, path.parent)
    if problem := unusable_name(Path(text)):
        raise SceneError(f"scene = {shortened(text)} is not allowed: {problem}")
    if not Path(text).exists() and not text.endswith(".toml"):
        raise SceneError(f"{text}: neither a scene file nor a built-in scene ({', '.join(builtin_scenes())})")
    return load_scene(text)
