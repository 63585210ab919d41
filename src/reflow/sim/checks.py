"""Input checks shared by the API: each failure is a ValueError that names the field,
the value and what is allowed."""

from __future__ import annotations

import math
import operator

import numpy as np


def fail(name: str, value, allowed: str) -> ValueError:
    return ValueError(f"{name} = {shown(value)} is not allowed: {allowed}")


def shown(value) -> str:
    """``repr(value)``, but an integer beyond any float (too long to read, or to print at all) by its size."""
    if isinstance(value, int) and value.bit_length() > 128:
        return f"an integer of {value.bit_length()} bits"
    return repr(value)


def describe(value) -> str:
    if isinstance(value, np.ndarray):
        return f"array of shape {value.shape} and dtype {value.dtype}"
    return repr(value)


def number(name: str, value) -> float:
    """A finite real number (not a bool, not a string, not a complex number)."""
    if isinstance(value, (bool, np.bool_, str, bytes, complex, np.complexfloating)):
        raise fail(name, value, "expected a real number")
    try:
        result = float(value)
    except OverflowError:  # an integer beyond any float
        raise fail(name, value, "expected a finite number") from None
    except (TypeError, ValueError):
        raise fail(name, value, "expected a real number") from None
    if not math.isfinite(result):
        raise fail(name, value, "expected a finite number")
    return result


def at_most(bound: float, digits: int = 4) -> str:
    """``bound`` in ``digits`` significant digits, rounded down: a value copied from the message is allowed."""
    if not (math.isfinite(bound) and bound > 0) or float(f"{bound:.{digits}g}") <= bound:
        return f"{bound:.{digits}g}"
    unit = 10.0 ** (math.floor(math.log10(bound)) - digits + 1)
    shown = math.floor(bound / unit) * unit
    if float(f"{shown:.{digits}g}") > bound:  # the division rounded up
        shown -= unit
    return f"{shown:.{digits}g}"


def snapped(result: float, *bounds: float) -> float:
    """``result``, or the finite bound within float32's rounding of it: ``np.float32(0.49)`` is 0.49."""
    for bound in bounds:
        if math.isfinite(bound) and abs(result - bound) <= abs(bound) * 2.0**-24:
            return float(bound)
    return result


def in_range(name: str, value, low: float, high: float, *, low_open: bool = False) -> float:
    """A number in [low, high] (or (low, high]); a float32 rounding of a bound is the bound."""
    result = snapped(number(name, value), *((high,) if low_open else (low, high)))
    if (result <= low if low_open else result < low) or result > high:
        raise fail(name, value, f"must lie in {'(' if low_open else '['}{low:g}, {high:g}]")
    return result


def integer(name: str, value, low: int, high: int) -> int:
    try:
        if isinstance(value, bool):
            raise TypeError
        result = operator.index(value)
    except TypeError:
        raise fail(name, value, f"expected an integer in [{low}, {high}]") from None
    if not low <= result <= high:
        raise fail(name, value, f"must be an integer in [{low}, {high}]")
    return result


def choice(name: str, value, choices) -> str:
    if value not in choices:
        raise fail(name, value, "choose one of " + ", ".join(repr(c) for c in choices))
    return value


def vector(name: str, value, n: int, low: float = -math.inf, high: float = math.inf) -> tuple[float, ...]:
    """``n`` finite numbers, each in [low, high]; a bad element is named ``name[i]``."""
    if isinstance(value, (str, bytes, dict, set, frozenset)):  # a table's keys, or a set's arbitrary order
        raise fail(name, value, f"expected {n} numbers")
    try:
        items = tuple(value)
    except TypeError:
        raise fail(name, value, f"expected {n} numbers") from None
    if len(items) != n:
        raise fail(name, value, f"expected {n} numbers")
    return tuple(in_range(f"{name}[{i}]", v, low, high) for i, v in enumerate(items))


def index_name(dims: int) -> str:
    """How the arrays of a grid of ``dims`` dimensions are indexed, for messages."""
    return "[y, x]" if dims == 2 else "[z, y, x]"


def as_array(name: str, value, expected: str) -> np.ndarray:
    """``np.asarray(value)``, or the error that names ``name`` and what is ``expected`` (ragged lists;
    a masked array, whose mask asarray would drop)."""
    if isinstance(value, np.ma.MaskedArray) and np.ma.is_masked(value):
        raise fail(name, "a masked array", f"{expected}; fill the masked cells first (value.filled(...))")
    try:
        return np.asarray(value)
    except (ValueError, TypeError):
        raise fail(name, describe(value), expected) from None


def mask(name: str, value, shape: tuple[int, ...], *, indexed="[y, x]") -> np.ndarray:
    """A boolean (or 0/1) array of exactly ``shape``, as bool."""
    expected = f"expected a boolean array of shape {shape} (indexed {indexed})"
    result = as_array(name, value, expected)
    if result.dtype.kind not in "biu" or result.shape != shape:
        raise fail(name, describe(value), expected)
    if result.dtype.kind != "b" and not np.isin(result, (0, 1)).all():
        raise fail(name, describe(value), "expected booleans (or 0/1)")
    return result.astype(bool)


def array(
    name: str, value, shape: tuple[int, ...], low: float = -math.inf, high: float = math.inf, *, indexed="[y, x]"
) -> np.ndarray:
    """A finite real array of exactly ``shape``, as float64, every value in [low, high]; ``indexed``
    names the grid's axes for the error message."""
    result = as_array(name, value, f"expected a real-valued array of shape {shape}")
    if result.dtype.kind not in "iuf":
        raise fail(name, describe(value), f"expected a real-valued (integer or float) array of shape {shape}")
    if result.shape != shape:
        raise fail(name, describe(value), f"expected shape {shape} (indexed {indexed})")
    result = result.astype(np.float64)
    for bad, what in (
        (~np.isfinite(result), "must be finite"),
        ((result < low) | (result > high), f"must lie in [{low:g}, {high:g}]"),
    ):
        if bad.any():
            where = tuple(int(i) for i in np.argwhere(bad)[0])
            raise fail(
                name,
                describe(value),
                f"every value {what}; {int(bad.sum())} do not, first at {where}: {result[where].item()!r}",
            )
    return result


GRID_SIDES = ("width", "height", "depth")


def grid_sides(width, height, depth=None, largest=(2**31 - 1,) * 3) -> tuple[int, ...]:
    """(width, height) of a 2D grid, or (width, height, depth) of a 3D one, each an integer in
    [1, largest[axis]]."""
    sides = [width, height] + ([] if depth is None else [depth])
    return tuple(integer(name, side, 1, top) for name, side, top in zip(GRID_SIDES, sides, largest))
