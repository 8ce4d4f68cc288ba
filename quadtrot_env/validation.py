"""One way to validate every config (env, joystick, controllers): a :class:`Bound` per numeric field.

Each frozen config dataclass lists its numeric fields with a :class:`Bound` and calls
:func:`check_fields` in ``__post_init__``; bools go through :func:`check_flags`. A bad value raises
a ValueError that names the field, the value and the allowed range.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Bound:
    """Allowed values of a numeric field: ``low`` to ``high`` (each end closed unless ``open_*``)."""

    low: float
    high: float
    unit: str = ""
    integer: bool = False
    open_low: bool = False
    open_high: bool = False

    def contains(self, x: float) -> bool:
        above = x > self.low if self.open_low else x >= self.low
        below = x < self.high if self.open_high else x <= self.high
        return above and below

    @property
    def interval(self) -> str:
        """E.g. ``(0, 3600] s``."""
        text = f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}{')' if self.open_high else ']'}"
        return f"{text} {self.unit}" if self.unit else text

    def __str__(self) -> str:
        return f"{'an integer' if self.integer else 'a finite number'} in {self.interval}"


def checked_number(name: str, value: Any, bound: Bound) -> int | float:
    """``value`` as a plain ``int``/``float`` if it is a real number (numpy scalars included, bools
    and strings not) within ``bound``; else a ValueError naming the field, the value and the range."""
    kind = numbers.Integral if bound.integer else numbers.Real
    if isinstance(value, kind) and not isinstance(value, bool):
        number = int(value) if bound.integer else float(value)
        if math.isfinite(number) and bound.contains(number):
            return number
    raise ValueError(f"{name} must be {bound}; got {value!r}")


def checked_range(name: str, value: Any, bound: Bound) -> tuple[float, float]:
    """A ``(low, high)`` pair (tuple or list) of numbers within ``bound`` with ``low <= high``."""
    if not (isinstance(value, (tuple, list)) and len(value) == 2):
        raise ValueError(f"{name} must be a (low, high) pair, each in {bound.interval}; got {value!r}")
    low, high = (checked_number(f"{name}[{i}]", v, bound) for i, v in enumerate(value))
    if low > high:
        raise ValueError(f"{name} must have low <= high; got {value!r}")
    return (low, high)


def check_fields(obj: Any, prefix: str, scalars: dict[str, Bound], ranges: dict[str, Bound] | None = None) -> None:
    """Check and normalise the listed fields of a frozen dataclass in place; ``None`` passes only
    for the fields named in the class's ``_NULLABLE``."""
    optional = getattr(obj, "_NULLABLE", ())
    for name, bound in scalars.items():
        value = getattr(obj, name)
        if value is not None or name not in optional:
            object.__setattr__(obj, name, checked_number(prefix + name, value, bound))
    for name, bound in (ranges or {}).items():
        value = getattr(obj, name)
        if value is not None or name not in optional:
            object.__setattr__(obj, name, checked_range(prefix + name, value, bound))


def check_flags(obj: Any, prefix: str, names: tuple[str, ...]) -> None:
    """Each of ``names`` must be a bool (numpy's included, stored as ``bool``); else a ValueError."""
    for name in names:
        value = getattr(obj, name)
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{prefix}{name} must be True or False; got {value!r}")
        object.__setattr__(obj, name, bool(value))
