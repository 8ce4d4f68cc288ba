"""Shared plumbing for classical policies that follow SB3's ``predict`` interface."""

from __future__ import annotations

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
