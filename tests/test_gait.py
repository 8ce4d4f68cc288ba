"""Foot trajectories: quintics, the paper's trot (SPEC §4) and the stand-up planner (SPEC §7)."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrot_env import constants as C
from quadtrot_env.gait import FootPlanner, TrotGait, quintic_blend, quintic_coefficients, quintic_eval

PERIOD, HEIGHT, LENGTH = 2.0, 0.04, 0.10  # the paper's T0, h, s
LF, RF, LH, RH = (C.LEG_NAMES.index(n) for n in ("LF", "RF", "LH", "RH"))
EPS = 1e-7


@pytest.fixture(scope="module")
def gait() -> TrotGait:
    return TrotGait(period=PERIOD, step_height=HEIGHT, step_length=LENGTH)


def _poly(coeffs: np.ndarray, t: np.ndarray, deriv: int) -> np.ndarray:
    """Independent evaluation of ``Σ a_k t^k`` or its derivatives."""
    out = np.zeros(np.broadcast_shapes(coeffs.shape[:-1], np.shape(t)))
    for k in range(deriv, 6):
        factor = np.prod(np.arange(k - deriv + 1, k + 1)) if deriv else 1.0
        out = out + factor * coeffs[..., k] * t ** (k - deriv)
    return out


# --------------------------------------------------------------------------------------------
# Quintics
# --------------------------------------------------------------------------------------------


def test_quintic_coefficients_meet_boundary_conditions() -> None:
    rng = np.random.default_rng(30)
    n = 64
    p0, v0, a0, p1, v1, a1 = rng.uniform(-2, 2, (6, n))
    T = rng.uniform(0.1, 3.0, n)
    c = quintic_coefficients(p0, v0, a0, p1, v1, a1, T)
    assert c.shape == (n, 6)
    for deriv, start, end in ((0, p0, p1), (1, v0, v1), (2, a0, a1)):
        np.testing.assert_allclose(_poly(c, np.zeros(n), deriv), start, atol=1e-10)
        np.testing.assert_allclose(_poly(c, T, deriv), end, atol=1e-9)
    # quintic_eval agrees with the independent evaluation.
    t = rng.uniform(0, 1, n) * T
    for deriv, value in enumerate(quintic_eval(c, t)):
        np.testing.assert_allclose(value, _poly(c, t, deriv), rtol=1e-12, atol=1e-12)


def test_quintic_coefficients_broadcast() -> None:
    rng = np.random.default_rng(31)
    p0 = rng.uniform(-1, 1, (3, 4))
    c = quintic_coefficients(p0, 0.0, 0.0, 1.0, 0.5, 0.0, 2.0)
    assert c.shape == (3, 4, 6)
    np.testing.assert_allclose(_poly(c, 2.0, 0), 1.0, atol=1e-12)
    np.testing.assert_allclose(_poly(c, 2.0, 1), 0.5, atol=1e-12)
    np.testing.assert_allclose(c[..., 0], p0, atol=1e-15)


def test_quintic_matches_blend_for_normalised_case() -> None:
    c = quintic_coefficients(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0)
    np.testing.assert_allclose(c, [0, 0, 0, 10, -15, 6], atol=1e-12)
    tau = np.linspace(0, 1, 101)
    np.testing.assert_allclose(quintic_eval(c, tau)[0], quintic_blend(tau), atol=1e-12)
    np.testing.assert_allclose(quintic_blend([0.0, 0.5, 1.0]), [0.0, 0.5, 1.0], atol=1e-15)


@pytest.mark.parametrize("duration", [0.0, -1.0, np.nan, [1.0, 0.0, 2.0]])
def test_quintic_rejects_bad_duration(duration) -> None:
    with pytest.raises(ValueError):
        quintic_coefficients(0.0, 0.0, 0.0, 1.0, 0.0, 0.0, duration)


# --------------------------------------------------------------------------------------------
# The trot
# --------------------------------------------------------------------------------------------


def test_paper_parameters(gait: TrotGait) -> None:
    assert TrotGait() == gait  # the defaults are the paper's
    assert gait.speed == pytest.approx(0.1, abs=1e-15)
    assert gait.swing_duration == pytest.approx(1.0)
    # Periodicity condition v0·Ts = s.
    assert gait.speed * gait.swing_duration == pytest.approx(gait.step_length, abs=1e-15)
    np.testing.assert_array_equal(gait.phase_offsets[[LF, RH]], 0.0)
    np.testing.assert_array_equal(gait.phase_offsets[[RF, LH]], 0.5)
    np.testing.assert_allclose(gait.phase([0.0, 0.5, 2.5, -0.5]), [0.0, 0.25, 0.25, 0.75], atol=1e-15)
    tl = gait.leg_time(np.linspace(-3, 7, 1001))
    assert tl.shape == (1001, 4) and tl.min() >= 0.0 and tl.max() < gait.period


def _jump(gait: TrotGait, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    before, after = gait.offsets(t - EPS), gait.offsets(t + EPS)
    return (
        np.abs(after.position - before.position).max(),
        np.abs(after.velocity - before.velocity).max(),
        np.abs(after.acceleration - before.acceleration).max(),
    )


@pytest.mark.parametrize("cycle", [0, 3])
@pytest.mark.parametrize("frac", [0.0, 0.25, 0.5, 0.75])
def test_c2_continuity_at_switches_and_mid_swing(gait: TrotGait, cycle: int, frac: float) -> None:
    """Lift-off / touch-down of both pairs (multiples of T0/2) and mid-swing (T0/4, 3T0/4)."""
    t = (cycle + frac) * gait.period
    dp, dv, da = _jump(gait, t)
    # With eps = 1e-7 the largest smooth changes are |v|·2eps ~ 3e-8, |a|·2eps ~ 2e-7 and
    # |jerk|·2eps ~ 4e-6; any real discontinuity of the trajectory is orders of magnitude bigger.
    assert dp < 1e-6, dp
    assert dv < 1e-5, dv
    assert da < 1e-4, da
    # The swing flag does switch there (only at the half periods).
    flip = gait.offsets(t - EPS).swing != gait.offsets(t + EPS).swing
    assert np.all(flip) if frac in (0.0, 0.5) else not np.any(flip)


def test_swing_boundary_values(gait: TrotGait) -> None:
    Ts, v0, s, h = gait.swing_duration, gait.speed, gait.step_length, gait.step_height
    lift, land = gait.offsets(0.0), gait.offsets(Ts - 1e-9)
    legs = [LF, RH]  # the first pair lifts off at t = 0 and lands at Ts
    assert np.all(lift.swing[legs]) and np.all(land.swing[legs])
    for plan, x in ((lift, -s / 2), (land, s / 2)):
        np.testing.assert_allclose(plan.position[legs, 0], x, atol=1e-9)
        np.testing.assert_allclose(plan.position[legs, 2], 0.0, atol=1e-9)
        np.testing.assert_allclose(plan.velocity[legs, 2], 0.0, atol=1e-8)  # vertical velocity 0
        np.testing.assert_allclose(plan.acceleration[legs, 2], 0.0, atol=1e-7)  # vertical acceleration 0
        np.testing.assert_allclose(plan.velocity[legs, 0], -v0, atol=1e-8)  # forward velocity -v0
        np.testing.assert_allclose(plan.acceleration[legs, 0], 0.0, atol=1e-7)
    # The second pair at its own lift-off (Ts) and touch-down (T0).
    lift2, land2 = gait.offsets(Ts), gait.offsets(2 * Ts - 1e-9)
    for plan, x in ((lift2, -s / 2), (land2, s / 2)):
        assert np.all(plan.swing[[RF, LH]])
        np.testing.assert_allclose(plan.position[[RF, LH], 0], x, atol=1e-9)
        np.testing.assert_allclose(plan.velocity[[RF, LH], 2], 0.0, atol=1e-8)
        np.testing.assert_allclose(plan.velocity[[RF, LH], 0], -v0, atol=1e-8)
    # Apex at mid-swing.
    apex = gait.offsets(Ts / 2)
    np.testing.assert_allclose(apex.position[legs, 2], h, atol=1e-12)
    np.testing.assert_allclose(apex.velocity[legs, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(apex.position[legs, 0], 0.0, atol=1e-12)


def test_periodicity(gait: TrotGait) -> None:
    rng = np.random.default_rng(32)
    t = rng.uniform(0, 10, 500)
    a, b = gait.offsets(t), gait.offsets(t + gait.period)
    for field in ("position", "velocity", "acceleration"):
        np.testing.assert_allclose(getattr(b, field), getattr(a, field), atol=1e-9, err_msg=field)
    np.testing.assert_array_equal(a.swing, b.swing)


def test_diagonal_pairs_in_phase_and_half_period_apart(gait: TrotGait) -> None:
    t = np.linspace(0, 2 * gait.period, 1601)
    plan = gait.offsets(t)
    later = gait.offsets(t + gait.period / 2)
    for field in ("position", "velocity", "acceleration"):
        x, y = getattr(plan, field), getattr(later, field)
        np.testing.assert_array_equal(x[:, LF], x[:, RH], err_msg=field)
        np.testing.assert_array_equal(x[:, RF], x[:, LH], err_msg=field)
        np.testing.assert_allclose(y[:, RF], x[:, LF], atol=1e-9, err_msg=field)
    # Duty factor 1/2: exactly one pair is in the air at any time.
    assert np.all(plan.swing[:, LF] != plan.swing[:, RF])
    assert np.all(plan.swing[:, LF] == plan.swing[:, RH])
    # The first pair swings in the first half period.
    np.testing.assert_array_equal(plan.swing[:, LF], np.mod(t, gait.period) < gait.period / 2)


def test_shape_and_range(gait: TrotGait) -> None:
    t = np.concatenate([np.linspace(0, gait.period, 4001), [gait.period / 4, 3 * gait.period / 4]])
    plan = gait.offsets(t)
    assert plan.position.shape == (t.size, 4, 3) and plan.swing.shape == (t.size, 4)
    x, y, z = plan.position[..., 0], plan.position[..., 1], plan.position[..., 2]
    np.testing.assert_array_equal(y, 0.0)
    np.testing.assert_array_equal(plan.velocity[..., 1], 0.0)
    assert z.min() >= -1e-12
    assert z.max() == pytest.approx(gait.step_height, abs=1e-12)
    stance = ~plan.swing
    np.testing.assert_array_equal(z[stance], 0.0)
    # Stance: x runs linearly from +s/2 back to -s/2 at -v0.
    s = gait.step_length
    assert x[stance].max() <= s / 2 + 1e-12 and x[stance].min() >= -s / 2 - 1e-12
    assert x[stance].max() == pytest.approx(s / 2, abs=1e-3) and x[stance].min() == pytest.approx(-s / 2, abs=1e-3)
    np.testing.assert_allclose(plan.velocity[..., 0][stance], -gait.speed, atol=1e-15)
    # Swing: x is odd-symmetric about mid-swing, x(Ts - t) = -x(t), so its range is symmetric.
    # (With the paper's -v0 boundary velocity it overshoots ±s/2 slightly near the swing ends.)
    Ts = gait.swing_duration
    tl = np.linspace(0, Ts, 401)
    xs = gait.offsets(tl).position[:, LF, 0]
    xr = gait.offsets(Ts - tl - 1e-12).position[:, LF, 0]
    np.testing.assert_allclose(xr[1:], -xs[1:], atol=1e-9)
    assert -s / 2 - 0.02 < xs.min() <= -s / 2 + 1e-12
    assert s / 2 - 1e-12 <= xs.max() < s / 2 + 0.02


def test_x_range_over_cycle(gait: TrotGait) -> None:
    """Lift-off at -s/2 and touch-down at +s/2; the foot spans s plus the swing overshoot."""
    t = np.linspace(0, gait.period, 20001)
    x = gait.offsets(t).position[:, LF, 0]
    s = gait.step_length
    np.testing.assert_allclose(x.max(), -x.min(), atol=1e-9)
    assert s / 2 <= x.max() + 1e-12
    assert x.max() < s / 2 + 0.01


def _away_from_switches(t: np.ndarray, period: float, margin: float) -> np.ndarray:
    quarter = period / 4
    phase = np.mod(t, quarter)
    return (phase > margin) & (phase < quarter - margin)


@pytest.mark.parametrize("loaded", [False, True])
def test_derivatives_match_numeric_differences(gait: TrotGait, loaded: bool) -> None:
    """Velocity and acceleration are the derivatives of the position; ``loaded``: with the env's
    load-transfer window and the stance feet pressed into the rubber (the stance ramps move too)."""
    if loaded:
        gait = TrotGait(period=PERIOD, step_height=HEIGHT, step_length=LENGTH, handover=0.1, stance_depth=0.022)
    rng = np.random.default_rng(33)
    h = 1e-5
    t = rng.uniform(0, 2 * gait.period, 2000)
    t = t[_away_from_switches(t, gait.period, 3 * h)]
    assert t.size > 1500
    plus, minus, mid = gait.offsets(t + h), gait.offsets(t - h), gait.offsets(t)
    num_v = (plus.position - minus.position) / (2 * h)
    num_a = (plus.velocity - minus.velocity) / (2 * h)
    np.testing.assert_allclose(mid.velocity, num_v, atol=1e-7)
    # (the ramps' jerk is larger: 22 mm in 0.1 s, so the central difference of the velocity is coarser)
    np.testing.assert_allclose(mid.acceleration, num_a, atol=1e-5 if loaded else 1e-6)
    # Not trivially zero: the swing legs do accelerate.
    assert np.abs(mid.acceleration).max() > 0.1


@pytest.mark.parametrize(
    "kwargs",
    [
        {"period": -1.0},
        {"period": 0.0},
        {"period": np.inf},
        {"step_height": np.nan},
        {"step_height": -0.01},
        {"step_length": -0.1},
        {"step_length": np.nan},
        {"pairs": (("LF", "RF"), ("LF", "RH"))},
        {"pairs": (("LF", "RH"),)},
    ],
)
def test_trot_validation(kwargs) -> None:
    with pytest.raises(ValueError):
        TrotGait(**kwargs)


def test_other_pairing_and_parameters() -> None:
    gait = TrotGait(period=1.0, step_height=0.08, step_length=0.2, pairs=(("RF", "LH"), ("LF", "RH")))
    assert gait.speed == pytest.approx(0.4)
    np.testing.assert_array_equal(gait.phase_offsets[[RF, LH]], 0.0)
    np.testing.assert_array_equal(gait.phase_offsets[[LF, RH]], 0.5)
    plan = gait.offsets(0.25)
    assert np.all(plan.swing[[RF, LH]]) and not np.any(plan.swing[[LF, RH]])
    np.testing.assert_allclose(plan.position[[RF, LH], 2], 0.08, atol=1e-12)


# --------------------------------------------------------------------------------------------
# The stand-up planner
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def planner(gait: TrotGait) -> FootPlanner:
    sx, sy = np.array([1, 1, -1, -1]), np.array([1, -1, 1, -1])
    home = np.stack([0.44775 * sx, 0.30116 * sy, np.full(4, -0.60047)], axis=-1)
    nominal = np.stack([0.3598 * sx, 0.30116 * sy, np.full(4, -0.47)], axis=-1)
    return FootPlanner(gait=gait, nominal=nominal, home=home, stand_duration=1.0)


def test_planner_starts_at_home_at_rest(planner: FootPlanner) -> None:
    plan = planner.plan(0.0)
    np.testing.assert_allclose(plan.position, planner.home, atol=1e-12)
    np.testing.assert_allclose(plan.velocity, 0.0, atol=1e-12)
    np.testing.assert_allclose(plan.acceleration, 0.0, atol=1e-12)
    assert not np.any(plan.swing)


def test_planner_handover_is_c2(planner: FootPlanner) -> None:
    T = planner.stand_duration
    before, after = planner.plan(T - EPS), planner.plan(T + EPS)
    assert np.abs(after.position - before.position).max() < 1e-6
    assert np.abs(after.velocity - before.velocity).max() < 1e-5
    assert np.abs(after.acceleration - before.acceleration).max() < 1e-4
    # Arrives exactly at the trot's first posture.
    start = planner.gait.offsets(0.0)
    np.testing.assert_allclose(planner.plan(T - 1e-12).position, planner.nominal + start.position, atol=1e-9)
    # Standing up is a real motion.
    assert np.abs(planner.plan(T / 2).position - planner.home).max() > 0.01


def test_planner_after_stand_is_nominal_plus_gait(planner: FootPlanner) -> None:
    T = planner.stand_duration
    rng = np.random.default_rng(34)
    t = T + rng.uniform(0, 8.0, 300)
    plan, trot = planner.plan(t), planner.gait.offsets(t - T)
    np.testing.assert_allclose(plan.position, planner.nominal + trot.position, atol=1e-12)
    np.testing.assert_allclose(plan.velocity, trot.velocity, atol=1e-12)
    np.testing.assert_allclose(plan.acceleration, trot.acceleration, atol=1e-12)
    np.testing.assert_array_equal(plan.swing, trot.swing)


def test_planner_stand_phase_derivatives(planner: FootPlanner) -> None:
    h = 1e-5
    t = np.linspace(0.01, planner.stand_duration - 0.01, 200)
    plus, minus, mid = planner.plan(t + h), planner.plan(t - h), planner.plan(t)
    np.testing.assert_allclose(mid.velocity, (plus.position - minus.position) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(mid.acceleration, (plus.velocity - minus.velocity) / (2 * h), atol=1e-6)


@pytest.mark.parametrize("stand", [0.0, -1.0, np.nan])
def test_planner_rejects_bad_stand_duration(gait: TrotGait, stand: float) -> None:
    with pytest.raises(ValueError):
        FootPlanner(gait=gait, nominal=np.zeros((4, 3)), home=np.zeros((4, 3)), stand_duration=stand)
