"""Units of the language, converted to SI at parse time."""

from __future__ import annotations

import math
import re

#: unit -> (dimension, factor to SI)
UNITS: dict[str, tuple[str, float]] = {
    "m": ("length", 1.0),
    "cm": ("length", 0.01),
    "mm": ("length", 0.001),
    "deg": ("angle", math.pi / 180.0),
    "rad": ("angle", 1.0),
    "s": ("time", 1.0),
    "ms": ("time", 0.001),
    "N": ("force", 1.0),
    "px": ("pixel", 1.0),
    "px/s": ("pixel_rate", 1.0),
    "m/s": ("velocity", 1.0),
    "cm/s": ("velocity", 0.01),
    "mm/s": ("velocity", 0.001),
    "m/s^2": ("acceleration", 1.0),
    "m/s2": ("acceleration", 1.0),
    "rad/s": ("angular_velocity", 1.0),
    "deg/s": ("angular_velocity", math.pi / 180.0),
}

#: What a bare number means for each dimension (its SI unit), for messages.
SI_UNIT = {"length": "m", "angle": "rad", "time": "s", "force": "N", "pixel": "px",
           "pixel_rate": "px/s", "velocity": "m/s", "acceleration": "m/s^2", "angular_velocity": "rad/s"}


#: The number part of a QUANTITY token (grammar/rlang.lark): sign, digits, fraction, exponent.
_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?")


def split_quantity(text: str) -> tuple[float, str | None]:
    """'100mm' -> (100.0, 'mm'); '0.4' -> (0.4, None)."""
    # the number is the longest prefix that is a number of the grammar's QUANTITY token ("1e3mm"
    # -> 1e3, "mm"); one regular-expression match, linear in the text (trying every prefix with
    # float() was quadratic: a 400k-character unit took 99 s)
    m = _NUMBER.match(text)
    if m is None:
        raise ValueError(f"not a number: {text!r}")
    return float(m.group(0)), text[m.end():] or None


def convert(value: float, unit: str | None) -> tuple[float, str | None]:
    """(SI value, dimension) of a number with a unit; KeyError for an unknown unit."""
    if unit is None:
        return value, None
    dim, factor = UNITS[unit]
    return value * factor, dim
