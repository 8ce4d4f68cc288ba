"""Result tables in markdown files, written between named markers by the code that measures them.

A block is the lines between ``<!-- NAME -->`` and ``<!-- /NAME -->``; :func:`replace_block`
puts a writer's lines there, so README's and the docs' result tables are rendered from the result
files, never typed (tests render each block and compare it with the committed text).
"""

from __future__ import annotations

from collections.abc import Sequence


def markers(name: str) -> tuple[str, str]:
    return f"<!-- {name} -->", f"<!-- /{name} -->"


def replace_block(text: str, name: str, lines: Sequence[str]) -> str:
    """``text`` with the lines between block ``name``'s markers replaced by ``lines``; a
    ValueError naming the markers where ``text`` lacks them."""
    start, end = markers(name)
    rows = text.splitlines()
    if start not in rows or end not in rows or rows.index(start) > rows.index(end):
        raise ValueError(f"the file needs the lines {start} and {end}, in that order")
    a, b = rows.index(start), rows.index(end)
    return "\n".join([*rows[: a + 1], *lines, *rows[b:]]) + "\n"
