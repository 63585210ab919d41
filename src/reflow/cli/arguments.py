"""Argument types shared by the commands: each bad value names itself and what is allowed."""

from __future__ import annotations

import argparse
from pathlib import Path


class Parser(argparse.ArgumentParser):
    """argparse's parser whose errors are one line, as reflow's own are, saying where the usage is."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _digits(text: str) -> bool:
    """ASCII digits only ("64²" is not a number, though str.isdigit says so)."""
    text = text.strip()
    return text.isascii() and text.isdigit()


def same_files(paths: dict[str, object]) -> None:
    """Refuse two of the command's files (options named by the keys; None: not given) that are one."""
    seen = {}
    for name, path in paths.items():
        if path is None:
            continue
        key = Path(path).resolve()
        if key in seen:
            raise ValueError(f"{name} = {str(path)!r} is not allowed: it is also {seen[key]}; give another file")
        seen[key] = f"{name} ({str(path)!r})"


def grid_size(text: str) -> tuple[int, int]:
    """Parse ``WxH``."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(_digits(p) for p in parts):
        raise argparse.ArgumentTypeError(f"size = {text!r} is not allowed: expected WIDTHxHEIGHT, e.g. 256x192")
    width, height = (int(p) for p in parts)
    if width < 1 or height < 1:
        raise argparse.ArgumentTypeError(f"size = {text!r} is not allowed: both sides must be >= 1")
    return width, height


def scene_size(text: str) -> tuple[int, ...]:
    """Parse ``WxH`` or, for 3D scenes, ``WxHxD``."""
    parts = text.lower().split("x")
    if len(parts) not in (2, 3) or not all(_digits(p) for p in parts):
        raise argparse.ArgumentTypeError(
            f"size = {text!r} is not allowed: expected WIDTHxHEIGHT, or WIDTHxHEIGHTxDEPTH in 3D, e.g. 64x48x32"
        )
    sides = tuple(int(p) for p in parts)
    if min(sides) < 1:
        raise argparse.ArgumentTypeError(f"size = {text!r} is not allowed: every side must be >= 1")
    return sides


def positive_int(text: str) -> int:
    if not _digits(text) or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected an integer >= 1")
    return int(text)


def int_in(low: int, high: int):
    """An argument type: an integer in [low, high] (the limits scene files put on the same keys)."""

    def parse(text: str) -> int:
        number = text.strip()
        if not _digits(number.removeprefix("-")) or not low <= int(number) <= high:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected an integer in [{low}, {high}]")
        return int(text)

    return parse


def float_in(low: float, high: float):
    """An argument type: a finite number in [low, high]."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = float("nan")
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a number in [{low:g}, {high:g}]")
        return value

    return parse


def non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value >= 0.0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: expected a finite number >= 0")
    return value
