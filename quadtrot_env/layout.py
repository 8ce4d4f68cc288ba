"""Named layouts of flat arrays: each layout is declared once as ``{name: size}`` and read by name.

A :class:`Layout` gives every field its slice (``layout["gyro"]``), its first index
(``layout.start("gyro")``, the form compiled kernels take: an int constant) and, for one-wide
fields, its index (``layout.index("roll")``). Code reads fields by these names only, so
reordering or resizing a field in its declaration moves every reader with it. (Compiled kernels
freeze such constants; :mod:`quadtrot_env.jit` recompiles them when a declaration changes.)
"""

from __future__ import annotations

from collections.abc import Iterator


def slices(sizes: dict[str, int]) -> dict[str, slice]:
    """Consecutive slices for ``{name: size}``, in declaration order."""
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out


class Layout:
    """The fields of a flat array, in order: ``Layout({"roll": 1, "gyro": 3})``."""

    def __init__(self, sizes: dict[str, int]) -> None:
        bad = {k: v for k, v in sizes.items() if not (isinstance(v, int) and v > 0)}
        if bad:
            raise ValueError(f"field sizes must be positive ints; got {bad}")
        self.sizes: dict[str, int] = dict(sizes)
        self.slices: dict[str, slice] = slices(self.sizes)
        self.size: int = sum(self.sizes.values())

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.sizes)

    def __len__(self) -> int:
        return len(self.sizes)

    def __contains__(self, name: object) -> bool:
        return name in self.sizes

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.sizes)

    def start(self, name: str) -> int:
        """Index of the first entry of field ``name``."""
        return self.slices[name].start

    def index(self, name: str) -> int:
        """Index of the one-wide field ``name`` (an error for wider fields)."""
        if self.sizes[name] != 1:
            raise ValueError(f"field {name!r} has {self.sizes[name]} entries; use start() or the slice")
        return self.slices[name].start

    def __repr__(self) -> str:
        return f"Layout({self.sizes})"
