"""Shared plumbing for classical policies that follow SB3's ``predict`` interface."""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from quadtrot_env import constants as C


def as_batch(obs: np.ndarray, size: int) -> tuple[np.ndarray, bool]:
    """``obs`` as a 2-D batch ``(n, size)`` and whether it came in unbatched."""
    arr = np.asarray(obs, dtype=np.float64)
    single = arr.ndim == 1
    batch = arr[None] if single else arr
    if batch.ndim != 2 or batch.shape[1] != size:
        raise ValueError(f"observation must have shape ({size},) or (n, {size}); got {arr.shape}")
    return batch, single


def zero_actions(n: int) -> np.ndarray:
    return np.zeros((n, C.N_JOINTS), dtype=np.float32)


def check_fields(config: Any, skip: tuple[str, ...] = ()) -> None:
    """Raise a ValueError naming the field and its range unless every field of the dataclass
    ``config`` (but ``skip``) is a bool where declared ``bool``, else a finite number >= 0."""
    name = type(config).__name__
    for f in fields(config):
        if f.name in skip:
            continue
        value = getattr(config, f.name)
        if f.type == "bool":
            if not isinstance(value, bool):
                raise ValueError(f"{name}.{f.name} must be True or False; got {value!r}")
        elif isinstance(value, bool) or not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name}.{f.name} must be a finite number >= 0; got {value!r}")
