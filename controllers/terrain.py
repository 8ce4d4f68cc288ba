"""The ground's slope from the feet on it: a plane fitted to the stance feet, as a blind robot feels it.

A level body on a slope needs its feet where the ground is: under the hips (so the centre of mass
stays over the support), the uphill ones higher. The plan puts every foot at one height below
the base; the PI's leg-vector method can only turn the legs about the base origin, which levels
the body but leaves the support where the feet are, ``h·sin θ`` (8.7 cm at 10°) uphill of the
centre of mass, and saturates the foot offsets. Knowing the slope, the feet can follow the ground
instead: every planned foot height is sheared by ``Δz = s·(x, y)`` (``s`` the ground's gradient,
``(x, y)`` the foot's planned place in the base frame), which is ±5 cm at 10° and keeps each
foot under its hip.

The gradient comes from proprioception only: the feet on the ground, by forward kinematics,
turned level by the IMU. Each pair ``(i, j)`` of feet on the ground gives ``Δz_ij = s·Δxy_ij``; the
estimate is the least-squares ``s`` over the recent pairs, with exponential forgetting (time
constant ``tau``): the running means ``A = <Δxy·Δxyᵀ>``, ``b = <Δxy·Δz>`` and
``s = (A + λI)⁻¹·b``. A trot's diagonal pairs each see one direction; the two diagonals and the
four-foot hand-overs together see both. ``λ`` (:data:`PRIOR`) pulls an unseen direction to flat.
:func:`shrink` then takes a deadband off the gradient's size: on flat ground the estimate wanders
by ±0.1-0.2° (millimetres of foot height), and on the paper's slow trot even that much breaks the
trot on most seeds (contact duty above 0.65 at 7 of 8 probe seeds against none without the shear),
which sits close to the edge of its floors.

Arrays are batched over robots ``n``; legs LF, RF, LH, RH; base frame {B}; SI units.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from quadtrot_env import constants as C
from quadtrot_env.rotations import turn_back

STATE_SIZE = 5
"""Columns of the running fit: ``A_xx, A_xy, A_yy, b_x, b_y`` (m², m²)."""
PRIOR = 1e-3
"""``λ`` (m²): a direction the feet have not spanned by more than ~3 cm reads flat."""
_PAIRS = np.array(list(combinations(range(C.N_LEGS), 2)))  # (6, 2)


def update_fit(
    fit: np.ndarray, feet: np.ndarray, roll_pitch: np.ndarray, contact: np.ndarray, alpha: float
) -> np.ndarray:
    """The running fit ``(n, 5)`` after one step.

    Args:
        fit: the fit so far ``(n, 5)`` (:data:`STATE_SIZE`); zeros at the start.
        feet: foot positions in {B} ``(n, 4, 3)`` (m), from the joint encoders.
        roll_pitch: IMU roll and pitch ``(n, 2)`` (rad), to turn the feet level.
        contact: ``(n, 4)`` bool, the feet on the ground.
        alpha: forgetting per step, ``dt / tau`` (clipped to 1).

    Rows with fewer than two feet on the ground keep their fit.
    """
    level = turn_back(-roll_pitch[:, None, 0], -roll_pitch[:, None, 1], feet)
    d = level[:, _PAIRS[:, 0]] - level[:, _PAIRS[:, 1]]  # (n, 6, 3)
    both = (contact[:, _PAIRS[:, 0]] & contact[:, _PAIRS[:, 1]]).astype(np.float64)  # (n, 6)
    count = both.sum(axis=1)
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    now = np.stack([dx * dx, dx * dy, dy * dy, dx * dz, dy * dz], axis=-1)  # (n, 6, 5)
    mean = (now * both[..., None]).sum(axis=1) / np.maximum(count, 1.0)[:, None]
    a = min(alpha, 1.0)
    return np.where((count > 0)[:, None], fit + a * (mean - fit), fit)


def shrink(slope: np.ndarray, deadband: float) -> np.ndarray:
    """``slope (n, 2)`` made ``deadband`` shorter (0 inside it), direction kept: ``s·max(|s| - d, 0)/|s|``."""
    size = np.linalg.norm(slope, axis=-1, keepdims=True)
    return slope * np.maximum(size - deadband, 0.0) / np.maximum(size, 1e-12)


def gradient(fit: np.ndarray) -> np.ndarray:
    """The ground's gradient ``s = (∂z/∂x, ∂z/∂y)`` in the levelled {B} ``(n, 2)`` from a fit ``(n, 5)``."""
    a_xx, a_xy, a_yy, b_x, b_y = fit.T
    a_xx, a_yy = a_xx + PRIOR, a_yy + PRIOR
    det = a_xx * a_yy - a_xy * a_xy
    return np.stack([a_yy * b_x - a_xy * b_y, a_xx * b_y - a_xy * b_x], axis=-1) / det[:, None]
