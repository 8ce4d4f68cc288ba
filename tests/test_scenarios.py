"""Scenario presets and commands: each knob does what it says, seeded and reproducible."""

from __future__ import annotations

import math

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import controllers  # noqa: F401  (registers base_policy="pi")
from quadtrot_env import constants as C
from quadtrot_env.config import SCENARIOS, QuadTrotConfig
from quadtrot_env.gait import gait_for_command
from quadtrot_env.observation import OBS_SLICES


def rollout(env: gym.Env, seed: int, steps: int) -> tuple[np.ndarray, list[dict]]:
    obs, _ = env.reset(seed=seed)
    rows, infos = [obs], []
    for _ in range(steps):
        obs, _, term, trunc, info = env.step(np.zeros(12))
        rows.append(obs)
        infos.append(info)
        if term or trunc:
            break
    return np.array(rows), infos


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_every_scenario_is_reproducible_and_walks(name):
    env = gym.make("QuadTrot-v0", scenario=name, episode_duration=2.0)
    a, infos = rollout(env, seed=3, steps=200)
    b, _ = rollout(env, seed=3, steps=200)
    np.testing.assert_array_equal(a, b)
    assert np.all(np.isfinite(a)) and not infos[-1]["fell"] and not infos[-1]["physics_error"]
    assert len(infos) == 200


def test_explicit_kwargs_override_the_preset():
    cfg = QuadTrotConfig.from_kwargs(scenario="push", push_force=50.0)
    assert cfg.push_force == 50.0 and cfg.push_interval == SCENARIOS["push"]["push_interval"]


def test_push_applies_a_horizontal_force_of_the_set_size():
    env = gym.make("QuadTrot-v0", scenario="push", push_force=120.0, push_interval=0.5, push_duration=0.2)
    env.reset(seed=0)
    core = env.unwrapped
    forces = []
    for _ in range(300):
        env.step(np.zeros(12))
        forces.append(core.data.xfrc_applied[core.world.ids.base_body].copy())
    forces = np.array(forces)
    pushing = np.linalg.norm(forces[:, :3], axis=1) > 0
    assert pushing[:100].sum() == 0  # no push during the stand-up
    assert 0.3 < pushing[100:].mean() < 0.5  # 0.2 s in every 0.5 s
    np.testing.assert_allclose(np.linalg.norm(forces[pushing, :3], axis=1), 120.0)
    assert np.all(forces[:, 2:] == 0)


def test_push_force_min_draws_each_push_in_its_range_on_the_same_schedule():
    """With ``push_force_min`` every push keeps its time and direction (drawn first) and gets a
    magnitude drawn uniformly in ``[push_force_min, push_force]``; without it every push is
    ``push_force``."""
    from quadtrot_env.episode_draws import PushSchedule

    args = (800.0, 0.1, 2.0, 1.0, 201.0)
    fixed = PushSchedule.sample(np.random.default_rng(4), *args)
    ranged = PushSchedule.sample(np.random.default_rng(4), *args, force_min=200.0)
    np.testing.assert_array_equal(fixed.starts, ranged.starts)
    np.testing.assert_allclose(np.linalg.norm(fixed.forces, axis=1), 800.0)
    magnitude = np.linalg.norm(ranged.forces, axis=1)
    assert 200.0 <= magnitude.min() < 300.0 and 700.0 < magnitude.max() <= 800.0  # 100 pushes span the range
    np.testing.assert_allclose(ranged.forces / magnitude[:, None], fixed.forces / 800.0, atol=1e-12)
    env = gym.make("QuadTrot-v0", push_force=800.0, push_force_min=200.0, push_interval=0.5).unwrapped
    env.reset(seed=2)
    drawn = np.linalg.norm(env.pipeline.push_forces[0, : env.pipeline.push_counts[0]], axis=1)
    assert np.all((drawn >= 200.0) & (drawn <= 800.0)) and np.ptp(drawn) > 100.0


def test_payload_adds_mass_with_an_offset_com_and_valid_inertia():
    flat = gym.make("QuadTrot-v0").unwrapped
    env = gym.make("QuadTrot-v0", scenario="payload").unwrapped
    b = env.world.ids.base_body
    coms = []
    for seed in range(3):
        env.reset(seed=seed)
        assert env.model.body_mass[b] == pytest.approx(flat.model.body_mass[b] + SCENARIOS["payload"]["payload_mass"])
        assert np.all(env.model.body_inertia[b] > 0)
        coms.append(env.model.body_ipos[b].copy())
    assert not np.allclose(coms[0], coms[1])
    shift = np.abs(np.array(coms) - flat.model.body_ipos[b])
    assert np.all(shift[:, :2] <= SCENARIOS["payload"]["payload_offset"])


def _mixed_episodes(seeds: range, **kwargs) -> list[tuple[bool, bool]]:
    """(has pushes, has the payload) of each seed's episode."""
    env = gym.make("QuadTrot-v0", scenario="push", payload_mass=10.0, payload_offset=0.1, **kwargs).unwrapped
    flat_mass = float(gym.make("QuadTrot-v0").unwrapped.model.body_mass[env.world.ids.base_body])
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        mass = float(env.model.body_mass[env.world.ids.base_body])
        assert mass == pytest.approx(flat_mass) or mass == pytest.approx(flat_mass + 10.0)
        out.append((bool(env.pipeline.push_counts[0] > 0), mass > flat_mass + 1.0))
    return out


def test_push_and_payload_probabilities_mix_the_four_cases_per_seed():
    # At the default probability of 1 nothing extra is drawn: tests/test_reference_traces.py's
    # push and payload traces, recorded before these knobs, still replay bit for bit.
    seeds = range(40)
    cases = _mixed_episodes(seeds, push_probability=0.5, payload_probability=0.5)
    assert cases == _mixed_episodes(seeds, push_probability=0.5, payload_probability=0.5)  # seeded
    counts = {case: cases.count(case) for case in set(cases)}
    assert len(counts) == 4 and min(counts.values()) >= 4, counts  # all four, none rare
    assert set(_mixed_episodes(range(5), push_probability=0.0, payload_probability=0.0)) == {(False, False)}
    assert set(_mixed_episodes(range(5), push_probability=1.0, payload_probability=0.0)) == {(True, False)}


@pytest.mark.parametrize("mass", [0.5, 10.0])
def test_a_point_mass_adds_by_the_parallel_axis_theorem(mass):
    """Total mass, CoM and the inertia tensor about the new CoM, from the formula (any mass > 0)."""
    from quadtrot_env.episode_draws import BodyInertia

    half = np.sqrt(0.5)
    body = BodyInertia(20.0, np.array([0.01, 0.0, 0.05]), np.array([0.2, 0.6, 0.7]), np.array([half, 0, 0, half]))
    p = np.array([0.1, -0.05, 0.02])
    out = body.with_point_mass(mass, p)
    com = (20.0 * body.ipos + mass * p) / (20.0 + mass)
    rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # iquat: 90 deg about z

    def point(m, r):
        return m * (r @ r * np.eye(3) - np.outer(r, r))

    tensor = rz @ np.diag(body.inertia) @ rz.T + point(20.0, body.ipos - com) + point(mass, p - com)
    r_out = np.empty(9)
    mujoco.mju_quat2Mat(r_out, out.iquat)
    r_out = r_out.reshape(3, 3)
    assert out.mass == pytest.approx(20.0 + mass) and np.allclose(out.ipos, com)
    np.testing.assert_allclose(r_out @ np.diag(out.inertia) @ r_out.T, tensor, atol=1e-12)
    assert body.with_point_mass(0.0, p) is body


def test_slope_tilts_the_ground_and_the_robot_starts_on_it():
    env = gym.make("QuadTrot-v0", slope_deg=8.0).unwrapped
    env.reset(seed=0)
    floor = env.model.geom(C.FLOOR_GEOM_NAME).id
    normal = env.data.geom_xmat[floor].reshape(3, 3)[:, 2]
    assert math.degrees(math.acos(normal[2])) == pytest.approx(8.0)
    assert normal[0] < 0  # uphill along +x
    for _ in range(50):
        _, _, term, _, info = env.step(np.zeros(12))
    assert not term and np.all(np.isfinite(info["base_pos"]))


def test_rough_terrain_is_seeded_and_has_the_set_amplitude():
    env = gym.make("QuadTrot-v0", terrain_amplitude=0.04).unwrapped
    t = env.model.hfield("terrain").id
    env.reset(seed=1)
    a = env.model.hfield_data.copy()
    env.reset(seed=2)
    b = env.model.hfield_data.copy()
    env.reset(seed=1)
    np.testing.assert_array_equal(env.model.hfield_data, a)
    assert not np.array_equal(a, b)
    assert a.min() == 0.0 and a.max() == pytest.approx(1.0) and env.model.hfield_size[t][2] == 0.04


def test_friction_range_is_sampled_per_episode():
    env = gym.make("QuadTrot-v0", friction=(0.3, 0.4)).unwrapped
    values = []
    for seed in range(4):
        env.reset(seed=seed)
        mu = env.model.geom_friction[env.world.ids.foot_geoms, 0]
        assert np.all((mu >= 0.3) & (mu <= 0.4))
        values.append(mu[0])
    assert len(set(values)) == 4


def test_imu_latency_delays_the_observation():
    delayed = gym.make("QuadTrot-v0", imu_latency=0.02)  # two control steps
    clean = gym.make("QuadTrot-v0")
    a, _ = rollout(clean, seed=0, steps=150)
    b, _ = rollout(delayed, seed=0, steps=150)
    gyro = slice(4, 7)
    np.testing.assert_allclose(b[3:150, gyro], a[1:148, gyro], atol=1e-3)  # same robot, shifted readings
    assert not np.allclose(b[3:150, gyro], a[3:150, gyro], atol=1e-3)


def test_imu_noise_changes_observations_not_the_simulator_metrics():
    noisy = gym.make("QuadTrot-v0", imu_noise=0.01, gyro_noise=0.1)
    obs, _ = noisy.reset(seed=0)
    g = obs[:3]
    assert abs(np.linalg.norm(g) - 1.0) < 1e-9 and not np.allclose(g, [0, 0, -1], atol=1e-4)
    _, _, _, _, info = noisy.step(np.zeros(12))
    assert abs(info["roll_deg"]) < 0.5  # info reads the simulator, not the IMU


def test_domain_randomization_varies_mass_gain_and_friction_within_ranges():
    env = gym.make("QuadTrot-v0", domain_randomization=True).unwrapped
    r, b = env.config.randomization, env.world.ids.base_body
    nominal = gym.make("QuadTrot-v0").unwrapped.model
    seen = set()
    for seed in range(3):
        env.reset(seed=seed)
        scale = env.model.body_mass[b] / nominal.body_mass[b]
        kp = env.model.actuator_gainprm[0, 0] / env.config.actuator_kp
        mu = env.model.geom_friction[env.world.ids.foot_geoms[0], 0]
        assert r.trunk_mass_scale[0] <= scale <= r.trunk_mass_scale[1]
        assert r.actuator_gain_scale[0] <= kp <= r.actuator_gain_scale[1]
        assert r.friction[0] <= mu <= r.friction[1]
        seen.add(round(scale, 6))
    assert len(seen) == 3


@pytest.mark.parametrize("speed", [0.0, 0.05, 0.3, 0.5])
def test_forward_speed_derives_the_gait(speed):
    period, step = gait_for_command(speed)
    assert 2 * step / period == pytest.approx(speed)
    env = gym.make("QuadTrot-v0", forward_speed=speed).unwrapped
    assert env.gait.period == period and env.gait.step_length == step
    assert env.command[0] == 0.0  # standing up


def test_fast_trot_walks_at_roughly_the_command():
    env = gym.make("QuadTrot-v0", forward_speed=0.3, episode_duration=4.0)
    _, infos = rollout(env, seed=0, steps=400)
    v = np.mean([i["forward_velocity"] for i in infos[150:]])
    assert not infos[-1]["fell"] and 0.2 < v < 0.36


def test_yaw_rate_command_turns_the_robot():
    env = gym.make("QuadTrot-v0", yaw_rate=0.3, episode_duration=5.0)
    obs, _ = env.reset(seed=0)
    yaw0 = env.unwrapped.heading0
    for _ in range(500):
        obs, *_ = env.step(np.zeros(12))
    data = env.unwrapped.data
    yaw = math.atan2(
        2 * (data.qpos[3] * data.qpos[6] + data.qpos[4] * data.qpos[5]), 1 - 2 * (data.qpos[5] ** 2 + data.qpos[6] ** 2)
    )
    assert math.degrees(yaw - yaw0) > 0.5 * math.degrees(0.3 * 4.0)  # at least half the commanded turn
    assert obs[OBS_SLICES["command"]][2] == pytest.approx(0.3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"scenario": "moon"}, "allowed"),
        ({"forward_speed": 1.2}, r"forward_speed must be a finite number in \[-0.5, 1\] m/s; got 1.2"),
        ({"lateral_speed": 0.4}, r"lateral_speed must be a finite number in \[-0.3, 0.3\] m/s"),
        ({"yaw_rate": -1.5}, r"yaw_rate must be a finite number in \[-1, 1\] rad/s"),
        ({"slope_deg": 30.0}, "slope_deg"),
        ({"friction": (0.5, 0.2)}, "friction"),
        ({"push_duration": 3.0}, "push_duration"),
        ({"push_probability": 1.5}, r"push_probability must be a finite number in \[0, 1\]; got 1.5"),
        ({"push_force": 100.0, "push_force_min": 150.0}, r"push_force_min 150.0 must not exceed push_force 100.0"),
        ({"push_force_min": -1.0}, r"push_force_min must be a finite number in \[0, 2000\] N"),
        ({"payload_probability": -0.1}, r"payload_probability must be a finite number in \[0, 1\]"),
        ({"base_policy": "mpc"}, "base_policy"),
        ({"forward_speed": 0.2, "step_length": 0.1}, "forward_speed"),
        ({"randomization": {"mass": (1, 2)}}, "allowed"),
    ],
)
def test_bad_scenario_values_raise_at_make_time(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        gym.make("QuadTrot-v0", **kwargs)


def test_base_policy_pi_adds_the_residual_to_the_pi_action():
    from controllers import PIAttitudeController
    from quadtrot_env.evaluation import episode_metrics, run_episode

    residual = gym.make("QuadTrot-v0", base_policy="pi")
    plain = gym.make("QuadTrot-v0")

    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(12), state

    a = run_episode(residual, Zero(), seed=4)
    b = run_episode(plain, PIAttitudeController(plain), seed=4)
    np.testing.assert_array_equal(a.rpy, b.rpy)  # zero residual on the PI = the PI itself
    assert episode_metrics(a)["max_abs_roll_deg"] < 0.5


@pytest.mark.parametrize(
    ("kwargs", "reading"),
    [
        ({"imu_latency": 0.02}, lambda u: u.imu_delay == (2, 0)),
        ({"scenario": "noisy_imu"}, lambda u: u.imu_delay == (0, 3)),  # the preset's 4 ms
        ({"actuator_kp": 1500.0}, lambda u: np.all(u.model.actuator_gainprm[:, 0] == 1500.0)),
        ({"friction": (0.3, 0.3)}, lambda u: np.all(u.model.geom_friction[u.world.ids.foot_geoms, 0] == 0.3)),
        ({"friction": None}, lambda u: np.all(u.model.geom_friction[:, 0] == u.world.nominal_friction)),
    ],
    ids=["imu_latency", "preset_imu_latency", "actuator_kp", "friction", "friction_none"],
)
def test_explicit_knobs_win_over_domain_randomization(kwargs, reading):
    env = gym.make("QuadTrot-v0", domain_randomization=True, **kwargs).unwrapped
    masses = set()
    for seed in range(4):
        env.reset(seed=seed)
        assert reading(env), f"seed {seed}: domain randomisation overrode {kwargs}"
        masses.add(float(env.model.body_mass[env.world.ids.base_body]))
    assert len(masses) == 4  # the knobs left alone are still randomised


@pytest.mark.parametrize("slope_deg", [-10.0, 10.0])
def test_height_limits_are_measured_above_the_slope(slope_deg):
    """A robot standing 3 m further along a slope is as high above the ground as at the start, so it
    has not fallen, though its world height is out of [min_height, max_height] there."""
    env = gym.make("QuadTrot-v0", slope_deg=slope_deg).unwrapped
    env.reset(seed=0)
    for _ in range(60):
        env.step(np.zeros(12))
    rise = 3.0 * math.tan(math.radians(slope_deg))
    env.data.qpos[0] += 3.0
    env.data.qpos[2] += rise
    mujoco.mj_forward(env.model, env.data)
    _, _, terminated, _, info = env.step(np.zeros(12))
    assert not (env.config.min_height <= info["base_pos"][2] <= env.config.max_height)
    assert not terminated and not info["fell"]
    env.data.qpos[2] += 0.6  # lifted 0.6 m off the slope: above max_height over the ground
    mujoco.mj_forward(env.model, env.data)
    _, _, terminated, _, info = env.step(np.zeros(12))
    assert terminated and info["fell"]
