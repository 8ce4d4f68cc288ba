"""Shared plumbing for classical policies that follow SB3's ``predict`` interface: the inputs of
``predict`` checked, each bad one refused with a ValueError that names it."""

from __future__ import annotations

from typing import Any

import numpy as np

from quadtrot_env import constants as C
from quadtrot_env.layout import Layout
from quadtrot_env.observation import OBS_SIZE, OBSERVATION

MAX_NAMED_ENTRIES = 6
"""Bad entries an error names (the rest are counted)."""


def as_batch(obs: np.ndarray, size: int) -> tuple[np.ndarray, bool]:
    """``obs`` as a 2-D batch ``(n, size)`` and whether it came in unbatched; a ValueError for
    another shape or for NaN/inf entries (named by field when ``size`` is the env's observation)."""
    arr = np.asarray(obs, dtype=np.float64)
    single = arr.ndim == 1
    batch = arr[None] if single else arr
    if batch.ndim != 2 or batch.shape[1] != size:
        raise ValueError(f"observation must have shape ({size},) or (n, {size}); got {arr.shape}")
    check_finite(batch, "observation", OBSERVATION if size == OBS_SIZE else None)
    return batch, single


def check_finite(rows: np.ndarray, what: str, layout: Layout | None = None) -> None:
    """A ValueError naming the NaN/inf entries of ``rows`` ``(n, k)`` (as ``field[i]`` of ``layout``
    when given, else by column), robot by robot; nothing when all are finite."""
    bad = ~np.isfinite(rows)
    if not bad.any():
        return
    robots, columns = np.nonzero(bad)
    named = [
        f"robot {r}: {_entry_name(c, layout)}={rows[r, c]}"
        for r, c in zip(robots[:MAX_NAMED_ENTRIES], columns, strict=False)
    ]
    more = len(robots) - len(named)
    raise ValueError(f"{what} has non-finite entries: {', '.join(named)}" + (f" and {more} more" if more else ""))


def _entry_name(column: int, layout: Layout | None) -> str:
    """``field[i]`` (``field`` for a one-wide field) of column ``column`` of ``layout``."""
    if layout is None:
        return f"[{column}]"
    for name in layout:
        part = layout[name]
        if part.start <= column < part.stop:
            return name if layout.sizes[name] == 1 else f"{name}[{column - part.start}]"
    raise IndexError(f"column {column} is outside {layout}")


def checked_state(state: Any, n: int, layout: Layout) -> np.ndarray:
    """A float64 copy of an SB3 ``state`` for ``n`` robots, ``(n, layout.size)`` (one robot's row
    ``(size,)`` is taken for ``n = 1``); a ValueError naming the shape it needs, or its NaN/inf
    entries by field."""
    try:
        arr = np.array(state, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"state must be a float array of shape ({n}, {layout.size}); got {state!r:.80}") from error
    if n == 1 and arr.shape == (layout.size,):
        arr = arr[None]
    if arr.shape != (n, layout.size):
        raise ValueError(
            f"state must have shape ({n}, {layout.size}); got {arr.shape} (one row per robot, as predict returns it)"
        )
    check_finite(arr, "state", layout)
    return arr


def checked_episode_start(episode_start: Any, n: int) -> np.ndarray:
    """SB3's ``episode_start`` for ``n`` robots as ``(n,)`` bools (one value is taken for ``n = 1``);
    a ValueError for another shape."""
    arr = np.asarray(episode_start)
    allowed = [(n,), ()] if n == 1 else [(n,)]
    if arr.shape not in allowed:
        raise ValueError(f"episode_start must have shape ({n},); got {arr.shape} (one flag per robot)")
    return arr.astype(bool).reshape(n)


def zero_actions(n: int) -> np.ndarray:
    return np.zeros((n, C.N_JOINTS), dtype=np.float32)
