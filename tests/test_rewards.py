"""Every reward term is the formula in ``QuadTrotEnv``'s docstring.

Expected values are computed here from the documented formulas, on hand-made inputs and on the
simulator's own state, never read back from the code under test:

* alive ``1``; attitude ``-(roll² + pitch²)``; forward_velocity ``exp(-(v_fwd - v_cmd)² / 0.1²)``;
  lateral_drift ``-v_lat²``; heading ``-heading_error²``; height ``-(z - x·tan(slope) - base_height)²``;
  action ``-|a|²``; action_rate ``-|a - a_prev|²``; torque ``-Σ τ²``; reward = Σ scale·term.
"""

from __future__ import annotations

import math
from dataclasses import fields

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import quadtrot_env
from quadtrot_env import rewards
from quadtrot_env.config import RewardScales
from quadtrot_env.tables import MOTION, REWARD_TERMS

SIGMA = 0.1  # the documented width (m/s) of the velocity-tracking kernel


def _documented_terms(
    roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd, a, a_prev, tau, contact, swing
) -> dict[str, float]:
    c_fwd, c_lat, c_yaw = cmd
    sigma_v = 0.5 * max(math.hypot(c_fwd, c_lat), 0.1)
    sigma_w = 0.5 * max(abs(c_yaw), 0.2)
    return {
        "alive": 1.0,
        "attitude": -(roll**2 + pitch**2),
        "forward_velocity": math.exp(-((v_fwd - c_fwd) ** 2) / SIGMA**2),
        "lateral_drift": -((v_lat - c_lat) ** 2),
        "heading": -(heading**2),
        "height": -(dz**2),
        "action": -float(np.sum(np.square(a))),
        "action_rate": -float(np.sum(np.square(np.asarray(a) - np.asarray(a_prev)))),
        "torque": -float(np.sum(np.square(tau))),
        "linear_tracking": math.exp(-((v_fwd - c_fwd) ** 2 + (v_lat - c_lat) ** 2) / sigma_v**2),
        "yaw_tracking": math.exp(-((yaw_rate - c_yaw) ** 2) / sigma_w**2),
        "gait": float(np.mean((np.asarray(contact) > 0.5) == (np.asarray(swing) < 0.5))),
    }


def test_reward_terms_are_laid_out_in_reward_scales_order():
    assert REWARD_TERMS.names == tuple(f.name for f in fields(RewardScales))
    assert tuple(f"reward_{f.name}" for f in fields(RewardScales)) == rewards.INFO_KEYS


@pytest.mark.parametrize(
    ("roll", "pitch", "heading", "v_fwd", "v_lat", "dz", "yaw_rate", "cmd"),
    [
        (0.1, 0.2, -0.3, 0.3, 0.05, -0.02, 0.0, (0.1, 0.0, 0.0)),  # pitch matters, σ = 0.1 (0.2 m/s error → e^-4)
        (0.0, -0.05, 0.0, 0.1, 0.0, 0.0, 0.3, (0.1, 0.0, 0.0)),
        (-0.2, 0.0, 0.7, -0.1, -0.2, 0.04, -0.5, (0.5, 0.2, -0.8)),  # wide σ for a large command
        (0.0, 0.0, 0.0, 0.02, -0.01, 0.0, 0.05, (0.0, 0.0, 0.0)),  # σ floors at 0.05 m/s, 0.1 rad/s
    ],
)
def test_each_term_is_its_formula_on_hand_made_states(roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd):
    rng = np.random.default_rng(7)
    a, a_prev, tau = rng.uniform(-1, 1, 12), rng.uniform(-1, 1, 12), rng.normal(0, 30, 12)
    motion = np.zeros(MOTION.size)
    for name, value in zip(
        ("roll", "pitch", "heading_error", "forward_velocity", "lateral_velocity", "height_error", "yaw_rate"),
        (roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate),
        strict=True,
    ):
        motion[MOTION[name]] = value
    contact, swing = (rng.uniform(size=4) > 0.5).astype(float), (rng.uniform(size=4) > 0.5).astype(float)
    scales = RewardScales(*(1.0 + k for k in range(len(REWARD_TERMS.names))))  # distinct per term
    out = np.empty(len(REWARD_TERMS.names))
    args = (a, a_prev, tau, contact, swing)
    total = rewards.scaled_terms(motion, np.array(cmd), *args, rewards.scale_vector(scales), out)
    expected = _documented_terms(roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd, *args)
    for name in REWARD_TERMS.names:
        assert out[REWARD_TERMS.index(name)] == pytest.approx(getattr(scales, name) * expected[name], rel=1e-12), name
    assert total == pytest.approx(sum(getattr(scales, k) * v for k, v in expected.items()), rel=1e-12)


def height_above_slope(qpos: np.ndarray, cfg) -> float:
    """The base's height (m) above the slope plane ``z = x·tan(slope)`` through the world origin."""
    return float(qpos[2] - qpos[0] * math.tan(math.radians(cfg.slope_deg)))


def _roll_pitch_yaw(quat: np.ndarray) -> tuple[float, float, float]:
    """z-y-x Euler angles from MuJoCo's own rotation matrix (not the package's conversion)."""
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, quat)
    R = R.reshape(3, 3)
    return math.atan2(R[2, 1], R[2, 2]), math.asin(-R[2, 0]), math.atan2(R[1, 0], R[0, 0])


@pytest.mark.parametrize(
    "kwargs", [{}, {"yaw_rate": 0.3, "forward_speed": 0.3, "lateral_speed": -0.1}, {"slope_deg": -10.0}]
)
def test_the_env_rewards_its_true_state_by_the_formulas(kwargs):
    """Each step's info terms equal the formulas applied to MuJoCo's state after that step."""
    scales = RewardScales(*(1.0 + 0.5 * k for k in range(len(REWARD_TERMS.names))))
    env = gym.make("QuadTrot-v0", reward_scales=vars(scales), **kwargs)
    u = env.unwrapped
    cfg = u.config
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    a_prev = np.zeros(12)
    yaw0 = _roll_pitch_yaw(u.data.qpos[3:7])[2]
    for k in range(160):
        a = rng.uniform(-0.3, 0.3, 12)
        _, reward, terminated, truncated, info = env.step(a)
        d = u.data
        roll, pitch, yaw = _roll_pitch_yaw(d.qpos[3:7])
        trotting = d.time >= cfg.stand_duration - 1e-9
        reference = yaw0 + cfg.yaw_rate * max(d.time - cfg.stand_duration, 0.0)
        heading = (yaw - reference + math.pi) % (2 * math.pi) - math.pi
        c, s = math.cos(reference), math.sin(reference)
        v_fwd, v_lat = c * d.qvel[0] + s * d.qvel[1], -s * d.qvel[0] + c * d.qvel[1]
        forward = u.gait.speed if cfg.forward_speed is None else cfg.forward_speed
        cmd = (forward, cfg.lateral_speed, cfg.yaw_rate) if trotting else (0.0, 0.0, 0.0)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, d.qpos[3:7])
        yaw_rate = float(R.reshape(3, 3)[2] @ d.qvel[3:6])  # free-joint ω is in the body frame
        tau = np.array([d.actuator(n).force[0] for n in quadtrot_env.constants.ACTUATOR_NAMES])
        expected = _documented_terms(
            roll,
            pitch,
            heading,
            v_fwd,
            v_lat,
            height_above_slope(d.qpos, cfg) - cfg.base_height,
            yaw_rate,
            cmd,
            a,
            a_prev,
            tau,
            info["foot_contact"],  # the gait term reads the env's own contact sensors and plan
            info["planned_swing"],
        )
        np.testing.assert_array_equal(info["command"], cmd)
        for name, value in expected.items():
            assert info[f"reward_{name}"] == pytest.approx(getattr(scales, name) * value, rel=1e-9, abs=1e-12), (
                k,
                name,
            )
        assert reward == pytest.approx(sum(info[key] for key in rewards.INFO_KEYS), rel=1e-12)
        a_prev = a
        assert not (terminated or truncated)


def test_the_gait_term_is_the_share_of_feet_doing_what_the_plan_says():
    stance, lf_rh_swing = np.zeros(4), np.array([1.0, 0.0, 0.0, 1.0])
    assert rewards.gait(np.ones(4), stance) == 1.0  # standing, all four down
    assert rewards.gait(np.array([0.0, 1.0, 1.0, 0.0]), lf_rh_swing) == 1.0  # a clean trot step
    assert rewards.gait(np.ones(4), lf_rh_swing) == 0.5  # the swing pair drags on the floor
    assert rewards.gait(np.array([1.0, 0.0, 0.0, 1.0]), lf_rh_swing) == 0.0  # the wrong pair in the air
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.zeros(12))
    assert info["reward_gait"] == 0.0  # weight 0 in QuadTrot-v0's defaults: its reward is unchanged
