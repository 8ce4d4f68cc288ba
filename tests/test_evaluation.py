"""The episode metrics against their documented formulas, on hand-made trajectories.

Each expected value is computed here from the definition in the docstring of
:func:`quadtrot_env.evaluation.episode_metrics` / :func:`~quadtrot_env.evaluation.gait_metrics`,
not read back from the code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadtrot_env.evaluation import Trajectory, episode_metrics, gait_metrics, gait_window

DT, STAND, PERIOD = 0.01, 1.0, 2.0
WEIGHT = 441.0


def _trajectory(duration: float = 9.0, **overrides) -> Trajectory:
    """A 100 Hz trajectory of an ideal trot: pair LF+RH in the air for the first 0.8 s of each
    period (after the stand-up), RF+LH half a period later; feet 40 mm up in the air, still on the
    ground; body walking straight at 0.1 m/s."""
    k = np.arange(1, round(duration / DT) + 1)  # step index; exact integer phases below
    t = k * DT
    n = len(t)
    trotting = k >= 100
    phase = np.mod(k - 100, 200)
    air_a = trotting & (phase >= 10) & (phase < 90)
    air_b = trotting & (phase >= 110) & (phase < 190)
    swing = np.stack([air_a, air_b, air_b, air_a], axis=1)
    feet = np.zeros((n, 4, 3))
    feet[..., 2] = np.where(swing, 0.05, 0.01)  # 40 mm above a 10 mm stance height
    base = np.zeros((n, 3))
    base[:, 0] = 0.1 * np.maximum(t - STAND, 0.0)
    base[:, 2] = 0.5
    fields = dict(
        time=t,
        rpy=np.zeros((n, 3)),
        base_pos=base,
        forward_velocity=np.where(t >= STAND, 0.1, 0.0),
        lateral_velocity=np.zeros(n),
        yaw_rate=np.zeros(n),
        velocity_error=np.zeros((n, 2)),
        reward=np.ones(n),
        foot_pos=feet,
        foot_contact=~swing,
        foot_force=np.where(swing, 0.0, 200.0),
        planned_swing=swing,
        fell=False,
        physics_error=False,
        ik_clamped_steps=0,
        heading_axes=np.eye(2),
        stand_duration=STAND,
        gait_period=PERIOD,
        weight=WEIGHT,
    )
    fields.update(overrides)
    return Trajectory(**fields)


def test_gait_window_is_whole_cycles_after_the_first_half_cycle():
    traj = _trajectory()
    keep = gait_window(traj)
    t = traj.time[keep]
    assert t[0] == pytest.approx(2.0) and t[-1] == pytest.approx(7.99)  # [2, 8): three whole cycles


def test_ideal_trot_metrics_follow_their_definitions():
    m = gait_metrics(_trajectory())
    for leg in ("LF", "RF", "LH", "RH"):
        assert m[f"lift_mm_{leg}"] == pytest.approx(40.0)
        assert m[f"duty_{leg}"] == pytest.approx(1.2 / 2.0)  # 0.8 s of every 2 s in the air
        assert m[f"swing_load_N_{leg}"] == 0.0
    assert m["min_swing_lift_mm"] == pytest.approx(40.0)
    assert m["diagonal_agreement"] == 1.0
    assert m["stance_slip_median_mps"] == 0.0
    assert m["swing_load_fraction"] == 0.0
    assert (m["min_duty"], m["max_duty"]) == pytest.approx((0.6, 0.6))


def test_a_dragging_foot_is_seen_by_lift_duty_agreement_and_load():
    traj = _trajectory()
    contact, force, feet = traj.foot_contact.copy(), traj.foot_force.copy(), traj.foot_pos.copy()
    lh = 2
    contact[:, lh] = True  # the left hind foot never leaves the floor ...
    force[traj.planned_swing[:, lh], lh] = 40.0  # ... and carries 40 N while it should swing
    feet[traj.planned_swing[:, lh], lh, 2] = 0.026  # it only rises 16 mm
    m = gait_metrics(_trajectory(foot_contact=contact, foot_force=force, foot_pos=feet))
    assert m["lift_mm_LH"] == pytest.approx(16.0) and m["min_swing_lift_mm"] == pytest.approx(16.0)
    assert m["duty_LH"] == 1.0 and m["max_duty"] == 1.0
    # RF and LH disagree whenever RF swings: 0.8 s of every 2 s.
    assert m["diagonal_agreement"] == pytest.approx(1.0 - 0.8 / 2.0)
    assert m["swing_load_N_LH"] == pytest.approx(40.0) and m["swing_load_fraction"] == pytest.approx(40.0 / WEIGHT)


@pytest.mark.parametrize("which", [1, -1])
def test_one_short_swing_shows_in_min_swing_lift_only(which):
    """A single swing of LF (its second, or its last complete one) that reaches only 20 mm."""
    traj = _trajectory()
    air = traj.planned_swing[:, 0].astype(np.int8)
    starts, ends = np.flatnonzero(np.diff(air) == 1) + 1, np.flatnonzero(np.diff(air) == -1) + 1
    complete = [(a, ends[ends > a][0]) for a in starts if (ends > a).any()]
    a, b = complete[which]
    feet = traj.foot_pos.copy()
    feet[a:b, 0, 2] = 0.03
    m = gait_metrics(_trajectory(foot_pos=feet))
    assert m["lift_mm_LF"] == pytest.approx(40.0) and m["min_swing_lift_mm"] == pytest.approx(20.0)


def test_slip_is_the_horizontal_speed_of_feet_in_contact():
    traj = _trajectory()
    feet = traj.foot_pos.copy()
    feet[:, :, 0] += 0.03 * traj.time[:, None]  # every foot slides forward at 3 cm/s
    m = gait_metrics(_trajectory(foot_pos=feet))
    assert m["stance_slip_median_mps"] == pytest.approx(0.03) and m["stance_slip_p95_mps"] == pytest.approx(0.03)


def test_attitude_path_and_straightness_metrics_follow_their_definitions():
    traj = _trajectory()
    t = traj.time
    rpy = np.zeros((len(t), 3))
    rpy[:, 0] = np.where(t >= 2.0, 0.3 * np.sin(2 * np.pi * t), 5.0)  # roll; the stand-up is not counted
    rpy[:, 1] = np.where(t >= 2.0, -0.6, 0.0)
    rpy[:, 2] = np.where(t >= 1.0, 0.2 * (t - 1.0), 0.0)  # heading error grows 0.2 deg/s from the trot's start
    base = traj.base_pos.copy()
    base[:, 1] = np.where(t >= 2.0, 0.04 * np.sin(np.pi * (t - 2.0)) + 0.005 * (t - 2.0), 0.0)
    m = episode_metrics(_trajectory(rpy=rpy, base_pos=base))
    settled = t >= STAND + PERIOD / 2
    assert m["max_abs_roll_deg"] == pytest.approx(np.max(np.abs(rpy[settled, 0])))
    assert m["max_abs_pitch_deg"] == pytest.approx(0.6)
    assert m["rms_pitch_deg"] == pytest.approx(0.6)
    assert m["rms_attitude_deg"] == pytest.approx(np.sqrt(np.mean(rpy[settled, 0] ** 2 + 0.36)))
    assert m["max_yaw_change_deg"] == pytest.approx(0.2 * (9.0 - 1.0), rel=1e-6)
    last = t >= t[-1] - PERIOD
    assert m["heading_drift_deg"] == pytest.approx(abs(np.mean(rpy[last, 2])))
    assert m["forward_distance_m"] == pytest.approx(0.1 * (9.0 - 1.0), abs=1e-9)
    assert m["lateral_drift_m"] == pytest.approx(abs(base[-1, 1] - base[np.argmax(t >= STAND), 1]))
    # The weave (±4 cm, one period long) is removed by the cycle average; the drift (5 mm/s) is not.
    # (moving averages are centred from t = 3 s to 8 s: one period inside the window at each end)
    assert m["max_sideways_m"] == pytest.approx(0.005 * (8.0 - 3.0), rel=0.02)
    assert m["lateral_sway_m"] == pytest.approx(0.04, rel=0.05)
    assert m["mean_speed_mps"] == pytest.approx(0.1)
    assert m["height_mean_m"] == pytest.approx(0.5) and m["height_std_m"] == pytest.approx(0.0, abs=1e-12)
    assert m["fell"] == 0.0 and m["duration_s"] == pytest.approx(9.0)


def test_sideways_of_an_episode_shorter_than_a_cycle_is_its_peak_to_peak():
    """Less than one gait cycle after t = stand + 1 s: no cycle average exists, so the drift is the
    whole lateral excursion of that window and the weave is not separated (0)."""
    traj = _trajectory(duration=3.0)
    base = traj.base_pos.copy()
    base[:, 1] = 0.01 * np.maximum(traj.time - 2.0, 0.0)
    m = episode_metrics(_trajectory(duration=3.0, base_pos=base))
    assert m["max_sideways_m"] == pytest.approx(0.01 * (3.0 - 2.0), rel=0.02) and m["lateral_sway_m"] == 0.0


def test_start_line_offset_counts_the_first_cycle_lurch_that_the_drift_leaves_out():
    """The body stands at +2.6 cm (the weave's extreme) at t = 1 s, then weaves ±2.6 cm about a line
    shifted 4 cm to the right within the first cycle: the start line through the t = 1 s position
    sees the 4 cm + 2.6 cm; the drift after t = 2 s, measured from its own first average, does not."""
    traj = _trajectory()
    t = traj.time
    base = traj.base_pos.copy()
    lurch = -0.04 * np.clip((t - STAND) / PERIOD, 0.0, 1.0)
    base[:, 1] = np.where(t >= STAND, 0.026 * np.cos(np.pi * (t - STAND)) + lurch, 0.026)
    m = episode_metrics(_trajectory(base_pos=base))
    assert m["start_line_offset_m"] == pytest.approx(0.04 + 0.026, rel=0.03)
    assert m["max_sideways_m"] < 0.02  # the average from t = 2 s on starts after most of the lurch


def test_start_line_offset_follows_the_heading_at_the_first_step():
    """A body walking straight along a heading 10° left of the reset heading is on its start line
    (0), though its sideways position in the reset axes grows; 1 cm beside that line reads 1 cm."""
    heading = np.radians(10.0)
    traj = _trajectory()
    t = traj.time
    along = 0.1 * np.maximum(t - STAND, 0.0)
    base = traj.base_pos.copy()
    base[:, 0], base[:, 1] = along * np.cos(heading), along * np.sin(heading)
    rpy = np.zeros((len(t), 3))
    rpy[:, 2] = 10.0
    assert episode_metrics(_trajectory(base_pos=base, rpy=rpy))["start_line_offset_m"] == pytest.approx(0.0, abs=1e-9)
    side = np.where(t >= 3.0, 0.01, 0.0)
    base[:, 0] -= side * np.sin(heading)
    base[:, 1] += side * np.cos(heading)
    assert episode_metrics(_trajectory(base_pos=base, rpy=rpy))["start_line_offset_m"] == pytest.approx(0.01)


def test_the_trot_slip_limit_follows_the_cadence_not_the_forward_speed():
    """A turn in place trots as fast as a brisk walk: it gets the fast trot's slip limit."""
    import gymnasium as gym

    from quadtrot_env.evaluation import TROT_MAX_SLIP_FAST, TROT_MAX_SLIP_SLOW, max_stance_slip

    assert max_stance_slip(gym.make("QuadTrot-v0").unwrapped.gait.period) == TROT_MAX_SLIP_SLOW
    turn = gym.make("QuadTrot-v0", forward_speed=0.0, yaw_rate=1.0).unwrapped.gait
    assert turn.speed == 0.0 and max_stance_slip(turn.period) == TROT_MAX_SLIP_FAST
    from quadtrot_env.evaluation import trots

    m = {"fell": 0.0, "physics_error": 0.0, "min_swing_lift_mm": 50.0, "min_duty": 0.55, "max_duty": 0.6}
    m |= {"diagonal_agreement": 0.9, "stance_slip_median_mps": (TROT_MAX_SLIP_SLOW + TROT_MAX_SLIP_FAST) / 2}
    assert trots(m, turn.period) and not trots(m, gym.make("QuadTrot-v0").unwrapped.gait.period)
    assert not trots(m | {"max_duty": 0.66}, turn.period)


def test_stance_profile_bins_contact_and_slip_by_the_phase_of_the_planned_stance():
    """Feet that leave the floor in the middle fifth of each planned stance and slide at 0.2 m/s, on
    a quarter of the load, in the last: the profile shows contact 0 and 100 %, slip NaN (no
    contact), 0 and 0.2 m/s, and the sliding feet's load against the holding feet's."""
    from benchmarks.stance_slip import stance_profile

    base = _trajectory()
    k = np.arange(1, base.time.size + 1)
    phase = np.mod(k - 100, 200)
    into = np.stack([np.mod(phase - start, 200) for start in (90, 190, 190, 90)], axis=1)  # steps into stance
    fifth = np.where(base.planned_swing, -1, into // 24)  # 120-step stances, 24 steps a fifth
    feet = base.foot_pos.copy()
    feet[..., 0] = np.cumsum(np.where(fifth == 4, 0.2 * DT, 0.0), axis=0)
    force = np.where(fifth == 4, 50.0, base.foot_force)
    profile = stance_profile(
        _trajectory(foot_pos=feet, foot_contact=~base.planned_swing & (fifth != 2), foot_force=force)
    )
    np.testing.assert_allclose(profile["contact"], [1.0, 1.0, 0.0, 1.0, 1.0])
    np.testing.assert_allclose(profile["slip_median_mps"], [0.0, 0.0, np.nan, 0.0, 0.2], atol=1e-12)
    assert profile["swing_contact"] == 0.0
    assert profile["sliding_load"] == pytest.approx(50.0 / base.weight)
    assert profile["holding_load"] == pytest.approx(200.0 / base.weight)
