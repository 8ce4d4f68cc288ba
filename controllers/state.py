"""Named per-robot state of the classical controllers (SB3's flat ``state`` array, read by name).

A controller's ``predict(obs, state, episode_start)`` takes and returns one flat float64 row per
robot, as SB3 does. Inside, every column belongs to a named field of a :class:`StateLayout`,
declared once with its shape per robot (``()`` for a scalar, ``(4, 2)`` for a per-leg pair), and
read or written through :meth:`StateLayout.get` and :meth:`StateLayout.set`. Flags (fields of
0/1 entries, e.g. "this leg is in the air") read back as bools. Layouts concatenate with ``+``, so
a controller that builds on another appends its fields after its parent's.
"""

from __future__ import annotations

import math

import numpy as np

from quadtrot_env.layout import Layout

FLAG_THRESHOLD = 0.5
"""A flag column reads True above this (it holds 0.0 or 1.0)."""


class StateLayout:
    """The fields of a controller's per-robot state, in column order: ``{name: shape}`` and the
    names among them that are flags."""

    def __init__(self, shapes: dict[str, tuple[int, ...]], flags: tuple[str, ...] = ()) -> None:
        unknown = set(flags) - set(shapes)
        if unknown:
            raise ValueError(f"flags {sorted(unknown)} are not fields of the layout")
        self.shapes: dict[str, tuple[int, ...]] = dict(shapes)
        self.flags: frozenset[str] = frozenset(flags)
        self.columns = Layout({name: math.prod(shape) for name, shape in self.shapes.items()})
        self.size: int = self.columns.size

    def __add__(self, other: StateLayout) -> StateLayout:
        shared = set(self.shapes) & set(other.shapes)
        if shared:
            raise ValueError(f"fields {sorted(shared)} are in both layouts")
        return StateLayout({**self.shapes, **other.shapes}, (*self.flags, *other.flags))

    def __getitem__(self, name: str) -> slice:
        """The columns of field ``name``."""
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.shapes

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.shapes)

    def get(self, state: np.ndarray, name: str) -> np.ndarray:
        """Field ``name`` of every robot, ``(n, *shape)`` (bools for a flag; a view where numpy can)."""
        shape = self.shapes[name]
        columns = self.columns[name]
        value = state[:, columns.start] if shape == () else state[:, columns].reshape(len(state), *shape)
        return value > FLAG_THRESHOLD if name in self.flags else value

    def set(self, state: np.ndarray, name: str, value: np.ndarray) -> None:
        """Write field ``name`` of every robot from ``value`` ``(n, *shape)`` (bools for a flag)."""
        columns = self.columns[name]
        if self.shapes[name] == ():
            state[:, columns] = np.asarray(value)[:, None]
        else:
            state[:, columns] = np.asarray(value).reshape(len(state), -1)

    def __repr__(self) -> str:
        return f"StateLayout({self.shapes}, flags={sorted(self.flags)})"
