"""Every reward term is the formula in ``QuadTrotEnv``'s docstring.

Expected values are computed here from the documented formulas, on hand-made inputs and on the
simulator's own state, never read back from the code under test:

* alive ``1``; attitude ``-(roll² + pitch²)``; forward_velocity ``exp(-(v_fwd - v_cmd)² / 0.1²)``;
  lateral_drift ``-v_lat²``; heading ``-heading_error²``; height ``-(z - x·tan(slope) - base_height)²``;
  action ``-|a|²``; action_rate ``-|a - a_prev|²``; torque ``-Σ τ²``; vertical_velocity ``-v_z²``;
  roll_pitch_rate ``-(ω_x² + ω_y²)``; feet_air_time ``Σ (t_air - target)·first_contact`` under a
  non-zero command; feet_clearance ``-Σ |z_foot - h|·√|v_xy|``; feet_slip ``-Σ contact·|v_xy|²``;
  termination ``-1`` on a fall; reward = Σ scale·term.
"""

from __future__ import annotations

import math
import re
from dataclasses import fields

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import quadtrot_env
from quadtrot_env import rewards, step_math
from quadtrot_env.config import RewardScales
from quadtrot_env.tables import FOOT, MOTION, PARAMS, REWARD_TERMS

SIGMA = 0.1  # the documented width (m/s) of the velocity-tracking kernel


def _documented_terms(
    roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd, a, a_prev, tau, contact, swing, feet
) -> dict[str, float]:
    """``feet``: the base's ``v_z``, ``ω_x``, ``ω_y`` and per foot (lists of 4) ``clearance``,
    ``speed``, ``first_contact``, ``air_time``, plus ``target``, ``height``, ``fell`` and the
    distance error ``distance`` (m, forward and lateral)."""
    c_fwd, c_lat, c_yaw = cmd
    f = feet
    moving = any(c != 0.0 for c in cmd)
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
        "vertical_velocity": -(f["v_z"] ** 2),
        "roll_pitch_rate": -(f["omega_x"] ** 2 + f["omega_y"] ** 2),
        "feet_air_time": sum((t - f["target"]) * c for t, c in zip(f["air_time"], f["first_contact"], strict=True))
        if moving
        else 0.0,
        "feet_clearance": -sum(
            abs(z - f["height"]) * math.sqrt(v) for z, v in zip(f["clearance"], f["speed"], strict=True)
        ),
        "feet_slip": -sum(v**2 for v, c in zip(f["speed"], contact, strict=True) if c > 0.5),
        "termination": -1.0 if f["fell"] else 0.0,
        "distance_tracking": math.exp(-(f["distance"][0] ** 2 + f["distance"][1] ** 2) / 0.25**2),
    }


def _feet_array(f: dict) -> np.ndarray:
    out = np.zeros((4, FOOT.size))
    for name in FOOT:
        out[:, FOOT.index(name)] = np.asarray(f[name])
    return out


def _params(target: float, height: float) -> np.ndarray:
    params = np.zeros(PARAMS.size)
    params[PARAMS["air_time_target"]], params[PARAMS["clearance_height"]] = target, height
    return params


def test_reward_terms_are_laid_out_in_reward_scales_order():
    assert REWARD_TERMS.names == tuple(f.name for f in fields(RewardScales))
    assert tuple(f"reward_{f.name}" for f in fields(RewardScales)) == rewards.INFO_KEYS


@pytest.mark.parametrize(
    ("roll", "pitch", "heading", "v_fwd", "v_lat", "dz", "yaw_rate", "cmd", "fell"),
    [
        (0.1, 0.2, -0.3, 0.3, 0.05, -0.02, 0.0, (0.1, 0.0, 0.0), False),  # pitch matters, σ = 0.1 (0.2 m/s → e^-4)
        (0.0, -0.05, 0.0, 0.1, 0.0, 0.0, 0.3, (0.1, 0.0, 0.0), True),
        (-0.2, 0.0, 0.7, -0.1, -0.2, 0.04, -0.5, (0.5, 0.2, -0.8), False),  # wide σ for a large command
        (0.0, 0.0, 0.0, 0.02, -0.01, 0.0, 0.05, (0.0, 0.0, 0.0), True),  # σ floors; no air time paid at rest
    ],
)
def test_each_term_is_its_formula_on_hand_made_states(roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd, fell):
    rng = np.random.default_rng(7)
    a, a_prev, tau = rng.uniform(-1, 1, 12), rng.uniform(-1, 1, 12), rng.normal(0, 30, 12)
    feet = {
        "v_z": float(rng.normal(0, 0.2)),
        "omega_x": float(rng.normal(0, 0.5)),
        "omega_y": float(rng.normal(0, 0.5)),
        "clearance": list(rng.uniform(-0.01, 0.06, 4)),
        "speed": list(rng.uniform(0, 1.5, 4)),
        "first_contact": [1.0, 0.0, 1.0, 0.0],
        "air_time": [0.25, 0.0, 0.04, 0.0],  # one long swing paid, one short one charged
        "target": 0.1,
        "height": 0.04,
        "fell": fell,
        "distance": list(rng.normal(0, 0.3, 2)),
    }
    motion = np.zeros(MOTION.size)
    for name, value in zip(
        ("roll", "pitch", "heading_error", "forward_velocity", "lateral_velocity", "height_error", "yaw_rate"),
        (roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate),
        strict=True,
    ):
        motion[MOTION[name]] = value
    motion[MOTION["vertical_velocity"]] = feet["v_z"]
    motion[MOTION["roll_rate"]], motion[MOTION["pitch_rate"]] = feet["omega_x"], feet["omega_y"]
    contact, swing = (rng.uniform(size=4) > 0.5).astype(float), (rng.uniform(size=4) > 0.5).astype(float)
    scales = RewardScales(*(1.0 + k for k in range(len(REWARD_TERMS.names))))  # distinct per term
    out = np.empty(len(REWARD_TERMS.names))
    args = (a, a_prev, tau, contact, swing)
    total = rewards.scaled_terms(
        motion,
        np.array(cmd),
        *args,
        _feet_array(feet),
        np.array(feet["distance"]),
        fell,
        _params(0.1, 0.04),
        rewards.scale_vector(scales),
        out,
    )
    expected = _documented_terms(roll, pitch, heading, v_fwd, v_lat, dz, yaw_rate, cmd, *args, feet)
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
    geoms = [u.model.geom(name).id for name in quadtrot_env.constants.FOOT_GEOM_NAMES]
    radius, dt, slope = u.model.geom_size[geoms, 0], u.dt, math.tan(math.radians(cfg.slope_deg))
    last_feet, aloft = u.data.geom_xpos[geoms].copy(), np.zeros(4)  # aloft: time in the air so far
    target = 0.5 * u.gait.air_duration  # the documented air-time target: half the planned swing
    touchdowns, distance, last_cmd = 0, np.zeros(2), (0.0, 0.0)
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
        if cmd[:2] != last_cmd:  # the distance error starts over with each command
            distance, last_cmd = np.zeros(2), cmd[:2]
        distance = np.clip(distance + dt * (np.array([v_fwd, v_lat]) - cmd[:2]), -1.0, 1.0)
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, d.qpos[3:7])
        yaw_rate = float(R.reshape(3, 3)[2] @ d.qvel[3:6])  # free-joint ω is in the body frame
        tau = np.array([d.actuator(n).force[0] for n in quadtrot_env.constants.ACTUATOR_NAMES])
        p = d.geom_xpos[geoms]
        contact = np.asarray(info["foot_contact"], dtype=float)
        np.testing.assert_array_equal(info["foot_pos"], p)
        landed = (contact > 0.5) & (aloft > 0)
        feet = {
            "v_z": d.qvel[2] - d.qvel[0] * slope,
            "omega_x": d.qvel[3],
            "omega_y": d.qvel[4],
            "clearance": list(p[:, 2] - p[:, 0] * slope - radius),
            "speed": list(np.hypot(*(p[:, :2] - last_feet[:, :2]).T) / dt),
            "first_contact": list(landed.astype(float)),
            "air_time": list(np.where(landed, aloft + dt, 0.0)),
            "target": target,
            "height": cfg.step_height,
            "fell": False,
            "distance": list(distance),
        }
        touchdowns += int(landed.sum()) if trotting else 0
        aloft = np.where(contact > 0.5, 0.0, aloft + dt)
        last_feet = p.copy()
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
            feet,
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
    assert touchdowns >= 1  # the air-time term was paid at least once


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


def test_the_feet_kernel_measures_speed_clearance_and_air_time_by_hand():
    """Two feet over five steps of 10 ms on a 0.1 slope: speeds by displacement, clearance above the
    slope plane minus the radius, and legged_gym's air-time count (the touchdown step included)."""
    params = np.zeros(PARAMS.size)
    params[PARAMS["control_dt"]], params[PARAMS["slope_tan"]] = 0.01, 0.1
    geoms, radius = np.array([2, 0]), np.array([0.03, 0.02])
    last, aloft, out = np.array([[[0.0, 0.0, 0.05], [1.0, 0.0, 0.12]]]), np.zeros((1, 2)), np.zeros((1, 2, FOOT.size))
    xpos = np.zeros((1, 3, 3))  # as a reset leaves them: ``last`` holds the feet where they start
    contacts = [(1, 1), (0, 1), (0, 1), (0, 0), (1, 0)]
    for k, (c0, c1) in enumerate(contacts):
        xpos[0, 2] = [0.003 * (k + 1), 0.004 * (k + 1), 0.05]  # foot 0 moves 5 mm a step (0.5 m/s)
        xpos[0, 0] = [1.0, 0.0, 0.12]  # foot 1 stands still, 10 cm above the slope plane
        step_math.feet(xpos, geoms, radius, np.array([[c0, c1]], dtype=float), params, np.array([0]), last, aloft, out)
        f = {name: out[0, :, FOOT.index(name)] for name in FOOT}
        assert f["speed"][0] == pytest.approx(0.5) and f["speed"][1] == 0.0
        assert f["clearance"] == pytest.approx([0.05 - 0.003 * (k + 1) * 0.1 - 0.03, 0.12 - 0.1 - 0.02])
        if k == 4:  # foot 0 left after step 1 and lands at step 5: aloft for steps 2..5
            assert f["first_contact"].tolist() == [1.0, 0.0] and f["air_time"] == pytest.approx([0.04, 0.0])
        else:
            assert f["first_contact"].tolist() == [0.0, 0.0] and f["air_time"].tolist() == [0.0, 0.0]
    assert aloft[0] == pytest.approx([0.0, 0.02])  # foot 1 has been up for two steps
    np.testing.assert_array_equal(last[0], xpos[0, geoms])


def test_new_terms_by_hand():
    """The legged terms on round numbers (each by its formula, worked out here)."""
    assert rewards.vertical_velocity(0.3) == pytest.approx(-0.09)
    assert rewards.roll_pitch_rate(0.5, -2.0) == pytest.approx(-4.25)
    first, air = np.array([1.0, 0.0, 1.0, 0.0]), np.array([0.3, 0.0, 0.05, 0.0])
    assert rewards.feet_air_time(air, first, 0.1, np.array([0.0, 0.0, 0.2])) == pytest.approx(0.2 - 0.05)
    assert rewards.feet_air_time(air, first, 0.1, np.zeros(3)) == 0.0  # a zero command pays no air time
    clearance, speed = np.array([0.04, 0.0, 0.08, 0.01]), np.array([4.0, 0.0, 1.0, 0.25])
    assert rewards.feet_clearance(clearance, speed, 0.04) == pytest.approx(-(0.0 + 0.0 + 0.04 * 1.0 + 0.03 * 0.5))
    assert rewards.feet_slip(np.array([1.0, 1.0, 0.0, 1.0]), speed) == pytest.approx(-(16.0 + 0.0 + 0.0625))
    assert rewards.termination(True) == -1.0 and rewards.termination(False) == 0.0


def test_the_new_terms_leave_quadtrot_v0_unchanged_and_pay_on_the_joystick():
    """Weight 0 in ``RewardScales``' defaults: ``QuadTrot-v0``'s reward is its old terms' sum."""
    new = ("vertical_velocity", "roll_pitch_rate", "feet_air_time", "feet_clearance", "feet_slip", "termination")
    assert all(getattr(RewardScales(), name) == 0.0 for name in new)
    plain, joystick = gym.make("QuadTrot-v0"), gym.make("QuadTrotJoystick-v0", episode_duration=3.0)
    plain.reset(seed=2)
    joystick.reset(seed=2)
    paid = dict.fromkeys(new, False)
    for _ in range(250):
        _, reward, *_, info = plain.step(np.zeros(12))
        assert all(info[f"reward_{name}"] == 0.0 for name in new)
        assert reward == pytest.approx(sum(v for k, v in info.items() if k.startswith("reward_")), abs=1e-12)
        _, reward, terminated, _, info = joystick.step(np.zeros(12))
        for name in new:
            paid[name] |= info[f"reward_{name}"] != 0.0
        assert reward == pytest.approx(sum(info[key] for key in rewards.INFO_KEYS), rel=1e-12)
        assert not terminated
    assert paid == {**dict.fromkeys(new, True), "termination": False}  # it does not fall


def test_the_joystick_docstring_table_gives_the_weights_it_runs_with():
    """Each row of the reward table in ``QuadTrotJoystickEnv``'s docstring names the weight the env uses,
    and the table covers every term."""
    from quadtrot_env.joystick import PEER_REWARD_WEIGHTS, QuadTrotJoystickEnv

    used = gym.make("QuadTrotJoystick-v0").unwrapped.config.reward_scales
    rows = [line.split("|")[1:-1] for line in QuadTrotJoystickEnv.__doc__.splitlines() if line.strip().startswith("|")]
    documented = {}
    for cells in rows[2:]:  # after the header and its rule
        for name in cells[0].split(","):
            documented[name.strip()] = float(cells[3])
    assert documented == {name: getattr(used, name) for name in rewards.TERM_NAMES}
    peers = {cells[0].strip(): cells[4] for cells in rows[2:]}
    for name, (weight, _) in PEER_REWARD_WEIGHTS.items():  # the peers' weight is in its row too
        assert weight in [float(x) for x in re.findall(r"\d+(?:\.\d+)?(?:e-?\d+)?", peers[name])], name
