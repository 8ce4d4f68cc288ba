"""Named layouts of flat arrays: each layout is declared once as ``{name: size}`` and read by name."""

from __future__ import annotations


def slices(sizes: dict[str, int]) -> dict[str, slice]:
    """Consecutive slices for ``{name: size}``, in declaration order."""
    out, start = {}, 0
    for name, size in sizes.items():
        out[name] = slice(start, start + size)
        start += size
    return out
