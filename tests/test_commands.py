"""Omnidirectional commands: the cadence, the strides, the reach check, leg odometry, the
foot-placement controller and the joystick task (issue 12). Short episodes; the full tables are
``benchmarks/bench_ladder.py``."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env
from controllers import FootPlacementConfig, FootPlacementPI, PIAttitudeController, PIConfig, PushRecoveryConfig
from quadtrot_env import rewards
from quadtrot_env.evaluation import episode_metrics, run_episode, trots
from quadtrot_env.gait import cadence_period, command_speed, gait_for_command, linear_stride
from quadtrot_env.joystick import CommandSampler
from quadtrot_env.odometry import contact_mean, foot_velocities, heading_frame


def _run(env: gym.Env, policy, seed: int, settle: float = 2.5) -> tuple[np.ndarray, bool, list[dict]]:
    """Mean (vx, vy, ωz) after ``stand + settle`` s, whether it fell, and every info."""
    obs, _ = env.reset(seed=seed)
    state, start, infos = None, True, []
    while True:
        action, state = policy.predict(obs, state, np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            break
    late = [i for i in infos if i["time"] >= env.unwrapped.config.stand_duration + settle]
    v = np.array([(i["forward_velocity"], i["lateral_velocity"], i["yaw_rate"]) for i in late]).mean(axis=0)
    return v, bool(terminated), infos


# --- gait ----------------------------------------------------------------------------------------


def test_cadence_is_the_documented_formula():
    assert cadence_period(0.0) == 2.0 and cadence_period(0.05) == 2.0  # the paper's period when slow
    assert cadence_period(0.2) == pytest.approx(1.0)  # 0.1 m steps: T0 = 2·0.1 / v
    assert cadence_period(0.5) == pytest.approx(0.6)  # held at 0.6 s to 0.5 m/s
    assert cadence_period(0.75) == pytest.approx(0.525)  # then 0.3 s shorter per m/s
    assert cadence_period(1.0) == pytest.approx(0.45)
    assert command_speed(0.0, 0.0, 1.0) == pytest.approx(0.45)  # a turn on the spot: ωz·0.45 m
    period, step = gait_for_command(-0.3)
    assert step == 0.0 and period == pytest.approx(cadence_period(0.3))  # backwards: strides, no forward step
    with pytest.raises(ValueError, match=r"lateral_speed must be in \[-0.3, 0.3\] m/s; got 0.5"):
        gait_for_command(0.2, 0.5)
    with pytest.raises(ValueError, match=r"forward_speed must be in \[-0.5, 1\] m/s"):
        gait_for_command(math.nan)


def test_linear_stride_sweeps_stance_feet_back_at_the_command():
    gait = quadtrot_env.TrotGait(0.6, 0.04, 0.0, handover=0.03)
    t = np.linspace(0.0, 0.6, 601)
    v = np.array([0.4, -0.2])
    x = linear_stride(gait.stride_fraction(t), v, gait.stance_duration)  # (t, 4, 3)
    stance = ~gait.offsets(t).swing
    rate = np.gradient(x, t, axis=0)[..., :2]
    inner = stance & np.roll(stance, 1, axis=0) & np.roll(stance, -1, axis=0)
    np.testing.assert_allclose(rate[inner], np.broadcast_to(-v, rate[inner].shape), atol=1e-6)
    assert np.all(x[..., 2] == 0.0)


# --- env -----------------------------------------------------------------------------------------


def test_info_command_is_the_command_once_trotting():
    env = gym.make("QuadTrot-v0", forward_speed=0.4, lateral_speed=-0.1, yaw_rate=0.2, episode_duration=1.2)
    env.reset(seed=0)
    commands = [(info["time"], info["command"]) for info in (env.step(np.zeros(12))[4] for _ in range(120))]
    for t, c in commands:
        np.testing.assert_array_equal(c, [0.4, -0.1, 0.2] if t >= 1.0 else [0.0, 0.0, 0.0])


def test_a_command_the_legs_cannot_reach_is_refused_with_the_command_named():
    with pytest.raises(ValueError, match=r"out of the leg's reach .* command \(vx, vy, wz\) = \(1.0, 0.0, 0.0\)"):
        gym.make("QuadTrot-v0", forward_speed=1.0, base_height=0.56)


@pytest.mark.parametrize(("command", "axis"), [((0.3, 0.2, 0.0), 1), ((-0.3, 0.0, 0.0), 0), ((0.0, 0.0, 0.8), 2)])
def test_the_pi_walks_sideways_backwards_and_turns_on_command(command, axis):
    env = gym.make(
        "QuadTrot-v0", forward_speed=command[0], lateral_speed=command[1], yaw_rate=command[2], episode_duration=5.0
    )
    v, fell, _ = _run(env, PIAttitudeController(env), seed=21)
    assert not fell
    assert np.sign(v[axis]) == np.sign(command[axis]) and abs(v[axis]) > 0.3 * abs(
        command[axis]
    )  # the PI lags sideways


@pytest.mark.parametrize(
    ("kwargs", "command"),
    [
        ({"lateral_speed": 0.3}, (0.1, 0.3, 0.0)),
        ({"yaw_rate": 1.0}, (0.1, 0.0, 1.0)),
        ({"yaw_rate": -1.0}, (0.1, 0.0, -1.0)),
        ({"forward_speed": 0.4, "yaw_rate": 0.2}, (0.4, 0.0, 0.2)),
    ],
)
def test_any_command_alone_picks_the_cadence_of_the_whole_command(kwargs, command):
    """A lateral or yaw command without ``forward_speed`` walks the paper's 0.1 m/s forward at the
    cadence of the whole command, as ``forward_speed`` does; ±1 rad/s alone is within reach."""
    env = gym.make("QuadTrot-v0", **kwargs)
    core = env.unwrapped
    period, step = gait_for_command(*command)
    assert period < 1.0  # the paper's 2 s would stride 0.3 m sideways, or out of reach for 1 rad/s
    assert core.gait.period == pytest.approx(period) and core.gait.step_length == pytest.approx(step)
    np.testing.assert_allclose(core.setup.command, command)
    assert core.config.stance_depth == pytest.approx(quadtrot_env.gait.stance_depth_for_period(period))


def test_a_gait_given_with_a_lateral_or_yaw_command_is_kept():
    env = gym.make("QuadTrot-v0", yaw_rate=0.2, gait_period=2.0, step_length=0.1)
    assert env.unwrapped.gait.period == 2.0 and env.unwrapped.gait.step_length == 0.1
    assert gym.make("QuadTrot-v0", lateral_speed=0.0).unwrapped.gait == gym.make("QuadTrot-v0").unwrapped.gait
    with pytest.raises(ValueError, match=r"forward_speed derives \['gait_period'\]; give one or the other"):
        gym.make("QuadTrot-v0", forward_speed=0.2, gait_period=1.0)


@pytest.mark.parametrize("seed", [310, 311])
def test_a_sideways_command_alone_is_walked(seed):
    """``lateral_speed=0.3`` alone: the PI stays up and FootPlacementPI walks it, without turning."""
    env = gym.make("QuadTrot-v0", lateral_speed=0.3, episode_duration=5.0)
    v, fell, _ = _run(env, PIAttitudeController(env), seed=seed)
    assert not fell and v[1] > 0.1
    v, fell, _ = _run(env, FootPlacementPI(env), seed=seed)
    assert not fell and abs(v[1] - 0.3) <= 0.05 and abs(v[2]) <= 0.05, v


def test_vector_robots_take_their_own_commands():
    """A robot given a lateral command by set_commands walks the single env made with it in the
    batch's gait (set_commands strides within the batch's gait; a single env made with the command
    alone would take the command's cadence)."""
    envs = gym.make_vec("QuadTrot-v0", num_envs=2, vectorization_mode="vector_entry_point", episode_duration=1.5)
    envs.unwrapped.set_commands(np.array([[0.1, 0.0, 0.0], [0.1, 0.05, 0.2]]))
    obs, _ = envs.reset(seed=40)
    batch_gait = {"gait_period": 2.0, "step_length": 0.1}
    single = gym.make("QuadTrot-v0", lateral_speed=0.05, yaw_rate=0.2, episode_duration=1.5, **batch_gait)
    s_obs, _ = single.reset(seed=41)
    np.testing.assert_array_equal(obs[1], s_obs)
    rng = np.random.default_rng(0)
    for _ in range(150):
        a = rng.uniform(-0.2, 0.2, (2, 12))
        obs, *_ = envs.step(a)
        s_obs, *_ = single.step(a[1])
        np.testing.assert_array_equal(obs[1], s_obs)
    with pytest.raises(ValueError, match="lateral_speed must be in"):
        envs.unwrapped.set_commands([0.1, 0.6, 0.0])


# --- leg odometry ----------------------------------------------------------------------------


def test_odometry_of_a_still_foot_is_minus_its_relative_velocity(our_kin):
    """Feet moved by joint rates so that each sweeps back at -v in {B}: the estimate is v."""
    rng = np.random.default_rng(1)
    q = np.tile([0.0, 0.6, -1.2], (2, 4, 1)) + rng.normal(0, 0.05, (2, 4, 3))
    v = np.array([[0.5, -0.1, 0.02], [-0.3, 0.2, 0.0]])
    J = our_kin.jacobian(q)
    qd = np.linalg.solve(J, -np.broadcast_to(v[:, None, :], (2, 4, 3))[..., None])[..., 0]
    gravity = np.tile([0.0, 0.0, -1.0], (2, 1))
    still = foot_velocities(our_kin, q, qd, np.zeros((2, 3)), gravity, rolling=0.0)
    est, valid = contact_mean(still, np.ones((2, 4), bool))
    np.testing.assert_allclose(est, v, atol=1e-9)
    assert valid.all()
    # The rolling term adds ρ·Ω × (r·up) per foot; a foot in the air does not count.
    contact = np.array([[True, False, False, False], [False, False, False, False]])
    est, valid = contact_mean(foot_velocities(our_kin, q, qd, np.zeros((2, 3)), gravity, rolling=1.0), contact)
    spin = our_kin.shank_angular_velocity(q, qd)[0, 0]
    r = np.atleast_1d(our_kin.foot_radius)[0]
    np.testing.assert_allclose(est[0], v[0] + np.cross(spin, [0.0, 0.0, r]), atol=1e-9)
    assert valid.tolist() == [True, False] and np.all(est[1] == 0.0)
    turned = heading_frame(np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 2)), np.array([0.5]))
    np.testing.assert_allclose(turned, [[math.cos(0.5), math.sin(0.5)]])


def test_each_foot_gives_its_own_estimate_and_the_stance_estimate_is_their_mean(our_kin):
    """``foot_velocities`` (n, 4, 3) gives each foot's estimate; ``contact_mean`` averages those of
    the feet in contact, and gives zero and ``False`` where none is."""
    rng = np.random.default_rng(2)
    q = np.tile([0.0, 0.6, -1.2], (1, 4, 1)) + rng.normal(0, 0.05, (1, 4, 3))
    qd = rng.normal(0, 0.5, (1, 4, 3))
    gyro, gravity = rng.normal(0, 0.3, (1, 3)), np.array([[0.0, 0.0, -1.0]])
    per_foot = foot_velocities(our_kin, q, qd, gyro, gravity)
    assert per_foot.shape == (1, 4, 3)
    contact = np.array([[True, False, True, True]])
    est, valid = contact_mean(per_foot, contact)
    assert valid[0]
    np.testing.assert_allclose(est[0], per_foot[0, [0, 2, 3]].mean(axis=0), atol=1e-12)
    np.testing.assert_array_equal(
        per_foot, foot_velocities(our_kin, q, qd, gyro, gravity, feet=our_kin.foot_positions(q))
    )
    mean, any_down = contact_mean(per_foot, np.zeros((1, 4), bool))
    assert not any_down[0] and np.all(mean == 0.0)


def test_odometry_tracks_the_true_velocity_of_a_fast_trot():
    env = gym.make("QuadTrot-v0", forward_speed=0.8, lateral_speed=0.1, episode_duration=8.0)
    off = FootPlacementConfig(stride_ki=0.0, raibert_gain=0.0, max_placement=0.0)
    policy = FootPlacementPI(env, off)
    obs, _ = env.reset(seed=5)
    state, errors, start = None, [], True
    while True:
        action, state = policy.predict(obs, state, np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if info["time"] >= 2.0:
            errors.append(
                policy.layout.get(state, "velocity")[0] - [info["forward_velocity"], info["lateral_velocity"]]
            )
        if terminated or truncated:
            break
    assert not terminated
    bias = np.abs(np.mean(errors, axis=0))
    assert np.all(bias < 0.05), bias  # m/s, from joint encoders, gyro, IMU and contacts only


def _observed(env: gym.Env, seed: int, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Observations ``(steps + 1, size)`` under zero actions from ``reset(seed)``, and the true
    (forward, lateral) velocity along the heading ``(steps, 2)`` after each step."""
    obs, _ = env.reset(seed=seed)
    seen, true = [obs], []
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(np.zeros(12))
        seen.append(obs)
        true.append((info["forward_velocity"], info["lateral_velocity"]))
        assert not (terminated or truncated)
    return np.array(seen), np.array(true)


@pytest.mark.parametrize("command", [(0.3, 0.0, 0.0), (-0.3, 0.0, 0.0), (0.5, 0.3, 0.0)])
def test_observe_odometry_appends_velocity_and_distance_error_and_changes_nothing_else(command):
    kwargs = {"base_policy": "pi", "held_command": list(command), "episode_duration": 5.0}
    plain = gym.make("QuadTrotJoystick-v0", **kwargs)
    env = gym.make("QuadTrotJoystick-v0", observe_odometry=True, **kwargs)
    size = plain.observation_space.shape[0]
    assert env.observation_space.shape == (size + 4,)
    assert list(env.unwrapped.observation_structure)[-3:] == ["command", "velocity_estimate", "distance_error"]
    base, _ = _observed(plain, 3, 450)
    seen, true = _observed(env, 3, 450)
    np.testing.assert_array_equal(seen[:, :size], base)  # the same episode, bit for bit
    assert np.all(seen[0, size:] == 0.0)  # a new episode starts standing still
    velocity, distance = seen[1:, size : size + 2], seen[1:, size + 2 :]
    late = slice(250, None)  # after 1 s of stand-up and 1.5 s of trot
    bias = np.abs(velocity[late].mean(axis=0) - true[late].mean(axis=0))
    assert np.all(bias < 0.05), bias  # m/s, from joint encoders, gyro, IMU and contacts only
    # the distance error integrates the estimate's error to the command from the trot's first step
    trot = round(env.unwrapped.config.stand_duration / env.unwrapped.dt)
    expected = np.cumsum(velocity[trot - 1 :] - command[:2], axis=0) * env.unwrapped.dt
    np.testing.assert_allclose(distance[trot - 1 :], np.clip(expected, -1.0, 1.0), atol=1e-12)


def test_the_vector_env_observes_the_odometry_as_its_single_envs_do():
    kwargs = {"base_policy": "pi", "held_command": [0.3, 0.0, 0.0], "episode_duration": 2.0, "observe_odometry": True}
    vec = gym.make_vec("QuadTrotJoystick-v0", num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    obs, _ = vec.reset(seed=8)
    for _ in range(150):
        obs, *_ = vec.step(np.zeros((2, 12)))
    for i in range(2):
        single, _ = _observed(gym.make("QuadTrotJoystick-v0", **kwargs), 8 + i, 150)
        np.testing.assert_array_equal(obs[i], single[-1])


def test_observe_odometry_must_be_a_flag():
    with pytest.raises(ValueError, match="observe_odometry must be True or False; got 'yes'"):
        gym.make("QuadTrot-v0", observe_odometry="yes")


# --- foot placement ------------------------------------------------------------------------


@pytest.mark.parametrize("command", [(1.0, 0.0, 0.0), (0.5, 0.3, 0.0)])
def test_foot_placement_tracks_fast_and_sideways_commands(command):
    env = gym.make(
        "QuadTrot-v0", forward_speed=command[0], lateral_speed=command[1], yaw_rate=command[2], episode_duration=9.0
    )
    v, fell, infos = _run(env, FootPlacementPI(env), seed=31, settle=3.0)
    assert not fell
    tolerance = np.maximum(0.1 * np.abs(command), 0.05)
    assert np.all(np.abs(v - command) <= tolerance), (v, command)
    tilt = np.array([(i["roll_deg"], i["pitch_deg"]) for i in infos if i["time"] >= 3.0])
    assert np.sqrt(np.mean(tilt**2, axis=0)).max() <= 2.0


def test_stride_feedback_is_what_makes_the_backward_walk_track():
    """Without its stride correction the controller walks backwards 25-35 % short of the command."""
    env = gym.make("QuadTrot-v0", forward_speed=-0.3, episode_duration=6.0)
    on, fell_on, _ = _run(env, FootPlacementPI(env), seed=32)
    off, fell_off, _ = _run(env, FootPlacementPI(env, FootPlacementConfig(stride_ki=0.0)), seed=32)
    assert not (fell_on or fell_off)
    assert abs(on[0] + 0.3) <= 0.05 < abs(off[0] + 0.3)


def test_foot_placement_starts_the_trot_from_where_the_stand_up_left_its_feet():
    """The controller's stride ramps up from standing as a sweep speed on the feet on the ground,
    from where they are: at the first step of trot its feet are the PI's, and they part from them by
    at most the command's speed a step, where blending the stride in as a position dragged them
    about 5 cm at once."""
    env = gym.make("QuadTrot-v0", forward_speed=0.1, episode_duration=2.0)
    fp, pi = FootPlacementPI(env), PIAttitudeController(env)
    obs, _ = env.reset(seed=7)
    fp_state = pi_state = None
    first_trot_step = round(env.unwrapped.config.stand_duration / env.unwrapped.dt)
    gap = []
    for k in range(first_trot_step + 10):  # all four feet are still down (the first lift-off follows)
        a_fp, fp_state = fp.predict(obs, fp_state, np.array([k == 0]))
        a_pi, pi_state = pi.predict(obs, pi_state, np.array([k == 0]))
        gap.append((a_fp - a_pi) * fp.max_offset)  # m
        obs, *_ = env.step(a_pi)
    gap = np.abs(np.array(gap))
    assert gap[:first_trot_step].max() < 1e-6  # the stand-up: the PI's feet
    assert np.abs(np.diff(gap, axis=0)).max() <= 0.1 * env.unwrapped.dt + 1e-6  # 0.1 m/s at most


def test_the_stride_average_is_the_mean_of_the_last_gait_period_of_samples():
    env = gym.make("QuadTrot-v0")
    policy = FootPlacementPI(env)  # placement_window = 1 gait period
    n = policy.window_steps
    assert n == round(policy.gait.period / policy.dt) and policy.state_size == FootPlacementPI.state_size + 2 * n + 1
    low_pass = FootPlacementPI(env, FootPlacementConfig(placement_window=0.0))
    assert low_pass.window_steps == 0 and low_pass.state_size == FootPlacementPI.state_size
    state = policy.initial_state(2)
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(n + 7, 2, 2))
    yes, both = np.ones(2, dtype=bool), np.array([True, False])
    for k, sample in enumerate(samples):
        out = policy._stride_average(state, sample, yes, both)
        assert np.allclose(out[0], samples[max(0, k + 1 - n) : k + 1, 0].mean(axis=0))
        assert np.all(out[1] == 0.0)  # not trotting: no samples kept
    held = policy._stride_average(state, np.full((2, 2), np.nan), np.zeros(2, dtype=bool), both)
    window = np.vstack([samples[-n + 1 :, 0], samples[-1:, 0]])  # a step without a sample repeats the last one
    assert np.allclose(held[0], window.mean(axis=0))
    assert np.all(policy._stride_average(state, samples[0], yes, np.zeros(2, dtype=bool)) == 0.0)


def test_landing_on_the_stride_mean_keeps_the_paper_s_trot_as_level_as_the_pi():
    """On the paper's 2 s trot the low-passed odometry still swings with the sway and bob, and a
    landing target that follows it moves each foot as it touches down: the pairs drift apart and the
    body rocks. Landing on the error averaged over the last stride (the default) does not."""
    env = gym.make("QuadTrot-v0", forward_speed=0.1, lateral_speed=0.0, episode_duration=10.0)
    low_pass = episode_metrics(run_episode(env, FootPlacementPI(env, FootPlacementConfig(placement_window=0.0)), 26))
    stride_mean = episode_metrics(run_episode(env, FootPlacementPI(env), seed=26))
    pi = episode_metrics(run_episode(env, PIAttitudeController(env), seed=26))
    assert trots(stride_mean, 2.0) and stride_mean["diagonal_agreement"] >= 0.95 > low_pass["diagonal_agreement"]
    assert stride_mean["rms_attitude_deg"] <= min(1.5 * pi["rms_attitude_deg"], 0.5 * low_pass["rms_attitude_deg"])


def test_foot_placement_config_rejects_bad_gains():
    with pytest.raises(
        ValueError, match=r"FootPlacementConfig.stride_ki must be a finite number in \[0, 1000\] 1/s; got -1"
    ):
        FootPlacementConfig(stride_ki=-1)
    with pytest.raises(TypeError, match="must be a PIConfig"):
        FootPlacementConfig(pi={"kp": 1.0})
    with pytest.raises(TypeError, match="must be a PushRecoveryConfig"):
        FootPlacementConfig(recovery={"quick_steps": 3})
    assert FootPlacementConfig.from_dict({"pi": {"kp": 2.0}, "recovery": {"quick_steps": 3}, "stride_ki": 0.5}) == (
        FootPlacementConfig(pi=PIConfig(kp=2.0), recovery=PushRecoveryConfig(quick_steps=3), stride_ki=0.5)
    )


# --- joystick --------------------------------------------------------------------------------


def test_joystick_resamples_seeded_commands_every_interval():
    env = gym.make("QuadTrotJoystick-v0", episode_duration=7.0, command_interval=2.0)
    env.reset(seed=9)
    schedule = env.unwrapped.command_schedule
    assert schedule.shape == (3, 3)
    seen = [(info["time"], info["command"]) for info in (env.step(np.zeros(12))[4] for _ in range(600))]
    for t, c in seen:
        expected = np.zeros(3) if t < 1.0 else schedule[min(int((t - 1.0 + 1e-9) // 2.0), 2)]
        np.testing.assert_allclose(c, expected, atol=0, rtol=0, err_msg=f"t={t}")
    env.reset(seed=9)
    np.testing.assert_array_equal(env.unwrapped.command_schedule, schedule)
    env.reset(seed=10)
    assert not np.array_equal(env.unwrapped.command_schedule, schedule)


def test_joystick_heading_reference_is_continuous_across_command_changes():
    env = gym.make(
        "QuadTrotJoystick-v0", episode_duration=6.0, command_interval=1.0, zero_fraction=0.0, small_fraction=0.0
    )
    pi = PIAttitudeController(env)
    _, fell, infos = _run(env, pi, seed=4, settle=0.0)
    assert not fell
    heading = np.array([i["heading_error_deg"] for i in infos])
    assert np.max(np.abs(np.diff(heading))) < 2.0  # degrees per 10 ms step: no jump at the changes


def test_joystick_draws_zero_small_and_full_commands():
    sampler = CommandSampler()
    rng = np.random.default_rng(0)
    draws = np.array([sampler.draw(rng) for _ in range(4000)])
    zero = np.all(draws == 0.0, axis=1)
    small = ~zero & np.all(np.abs(draws) <= [0.1, 0.1, 0.2], axis=1)
    assert 0.08 < zero.mean() < 0.12 and 0.18 < small.mean() < 0.26
    assert draws[:, 0].min() < -0.45 and draws[:, 0].max() > 0.95 and np.abs(draws[:, 2]).max() > 0.95


def test_joystick_holds_a_command_at_the_cadence_of_its_ranges():
    plain = gym.make("QuadTrotJoystick-v0", episode_duration=4.0)
    held = gym.make("QuadTrotJoystick-v0", episode_duration=4.0, held_command=[0.5, 0.3, 0.0])
    assert held.unwrapped.config.gait_period == plain.unwrapped.config.gait_period  # the training cadence
    held.reset(seed=2)
    np.testing.assert_array_equal(held.unwrapped.command_schedule, [[0.5, 0.3, 0.0]])
    *_, info = held.step(np.zeros(12))
    for _ in range(150):
        *_, info = held.step(np.zeros(12))
    np.testing.assert_array_equal(info["command"], [0.5, 0.3, 0.0])
    vec = gym.make_vec("QuadTrotJoystick-v0", num_envs=2, held_command=(0.0, 0.0, 1.0))
    vec.reset(seed=5)
    np.testing.assert_array_equal(vec.unwrapped.command_schedules, np.tile([0.0, 0.0, 1.0], (2, 5, 1)))
    with pytest.raises(
        ValueError, match=r"held_command\[0\] \(within forward_range\) must be .* \[0, 0.5\] m/s; got 1.0"
    ):
        gym.make("QuadTrotJoystick-v0", forward_range=(0.0, 0.5), held_command=(1.0, 0.0, 0.0))
    for bad in ((0.1, 0.0), "fast", (0.1, math.nan, 0.0)):
        with pytest.raises(ValueError, match="held_command"):
            gym.make("QuadTrotJoystick-v0", held_command=bad)


def test_joystick_tracking_reward_does_not_pay_standing_still():
    assert rewards.linear_tracking(0.0, 0.0, 0.1, 0.0) == pytest.approx(math.exp(-4))
    assert rewards.linear_tracking(0.0, 0.0, 1.0, 0.0) == pytest.approx(math.exp(-4))
    assert rewards.yaw_tracking(0.0, 0.4) == pytest.approx(math.exp(-4))
    env = gym.make("QuadTrotJoystick-v0", episode_duration=2.0)
    env.reset(seed=1)
    for _ in range(150):
        _, reward, *_, info = env.step(np.zeros(12))
        assert reward == pytest.approx(sum(info[k] for k in rewards.INFO_KEYS), rel=1e-12)
    assert info["reward_forward_velocity"] == 0.0 and info["reward_linear_tracking"] > 0.0


def test_joystick_refuses_command_kwargs_and_bad_ranges():
    with pytest.raises(TypeError, match=r"samples the command itself; drop \['forward_speed'\]"):
        gym.make("QuadTrotJoystick-v0", forward_speed=0.5)
    with pytest.raises(ValueError, match=r"forward_range\[1\] must be a finite number in \[-0.5, 1\] m/s; got 2.0"):
        gym.make("QuadTrotJoystick-v0", forward_range=(0.0, 2.0))
    with pytest.raises(ValueError, match="zero_fraction \\+ small_fraction must be <= 1"):
        gym.make("QuadTrotJoystick-v0", zero_fraction=0.6, small_fraction=0.6)


def test_joystick_command_interval_is_at_least_one_control_step_and_unknown_args_name_its_own():
    dt = gym.make("QuadTrotJoystick-v0").unwrapped.dt
    for env_id in ("QuadTrotJoystick-v0",):
        with pytest.raises(ValueError, match=r"command_interval must be at least one control step"):
            gym.make(env_id, command_interval=1e-6)
        with pytest.raises(ValueError, match=r"command_interval must be at least one control step"):
            gym.make_vec(env_id, num_envs=2, command_interval=dt / 2)
    assert gym.make("QuadTrotJoystick-v0", command_interval=dt).unwrapped.schedules.count > 1
    with pytest.raises(TypeError, match="unknown QuadTrotJoystick-v0 argument") as raised:
        gym.make("QuadTrotJoystick-v0", comand_interval=2.0)
    allowed = str(raised.value).split("allowed:")[1]
    assert "command_interval" in allowed and "zero_fraction" in allowed and "'forward_speed'" not in allowed


def test_joystick_vector_robots_walk_the_single_env_s_episodes_bit_for_bit():
    """Robot i of make_vec after reset(seed=s) is the single env reset with seed s + i: command
    timeline, heading reference and the autoreset into a second episode (same-step autoreset)."""
    kwargs = {"episode_duration": 2.5, "command_interval": 0.5, "zero_fraction": 0.0}
    envs = gym.make_vec("QuadTrotJoystick-v0", num_envs=2, autoreset_mode="same_step", **kwargs)
    assert isinstance(envs.unwrapped, quadtrot_env.QuadTrotJoystickVectorEnv)
    singles = [gym.make("QuadTrotJoystick-v0", **kwargs) for _ in range(2)]
    obs, _ = envs.reset(seed=20)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(env.reset(seed=20 + i)[0], obs[i])
        np.testing.assert_array_equal(env.unwrapped.command_schedule, envs.unwrapped.command_schedules[i])
    rng, seen = np.random.default_rng(0), set()
    for _ in range(300):  # 250 steps per episode: the second episode's commands are drawn at the autoreset
        actions = rng.uniform(-0.2, 0.2, size=(2, 12))
        obs, reward, terminated, truncated, infos = envs.step(actions)
        for i, env in enumerate(singles):
            o, r, term, trunc, info = env.step(actions[i])
            assert (term, trunc) == (terminated[i], truncated[i]) and r == reward[i]
            step_info = infos["final_info"] if (term or trunc) else infos
            np.testing.assert_array_equal(info["command"], step_info["command"][i])
            seen.add(tuple(info["command"]))
            if term or trunc:
                np.testing.assert_array_equal(o, infos["final_obs"][i])
                o, _ = env.reset()
                np.testing.assert_array_equal(env.unwrapped.command_schedule, envs.unwrapped.command_schedules[i])
            np.testing.assert_array_equal(o, obs[i])
    assert len(seen) == 1 + 2 * 3  # zero while standing up, then three commands per robot in 1.5 s of trot
    with pytest.raises(TypeError, match="samples its commands itself"):
        envs.unwrapped.set_commands((0.5, 0.0, 0.0))
    envs.close()


def test_the_yaw_hold_fades_on_fast_trots():
    """With the paper-trot yaw-hold gains a 1 m/s trot's heading swings by tens of degrees; scaled
    by (T0 / 2 s)² it stays within a few degrees."""
    env = gym.make("QuadTrot-v0", forward_speed=1.0, episode_duration=6.0)
    swings = {}
    for name, cfg in (("scaled", PIConfig()), ("full", PIConfig(yaw_hold_period=0.45))):
        _, fell, infos = _run(env, PIAttitudeController(env, cfg), seed=33, settle=2.0)
        heading = [i["heading_error_deg"] for i in infos if i["time"] >= 3.0]
        swings[name] = (fell, max(np.abs(heading)))
    assert not swings["scaled"][0] and swings["scaled"][1] < 8.0
    assert swings["full"][0] or swings["full"][1] > 2 * swings["scaled"][1]


def test_stance_feet_roll_partly_and_slip_partly():
    """What the odometry's rolling fraction calibrates: a loaded foot sphere's centre moves at a
    fraction of the pure-rolling rate ``Ω × r·up`` (the rest is slip of the contact point), between
    pure slip (0) and pure rolling (1) at slow and fast trots alike."""
    import mujoco

    from quadtrot_env.odometry import ROLLING_FRACTION

    fractions = []
    for speed in (0.3, 1.0):
        env = gym.make("QuadTrot-v0", forward_speed=speed, episode_duration=4.0)
        u = env.unwrapped
        pi = PIAttitudeController(env)
        obs, _ = env.reset(seed=11)
        state, start, moved, rolled, v6 = None, True, [], [], np.zeros(6)
        while True:
            action, state = pi.predict(obs, state, np.array([start]))
            start = False
            obs, _, terminated, truncated, info = env.step(action)
            if info["time"] > 2.0:
                for leg, geom in enumerate(u.world.ids.foot_geoms):
                    if info["foot_contact"][leg] and info["foot_force"][leg] > 50.0:
                        mujoco.mj_objectVelocity(u.model, u.data, mujoco.mjtObj.mjOBJ_GEOM, geom, v6, 0)
                        moved.append(v6[3])
                        rolled.append(np.cross(v6[:3], [0.0, 0.0, u.model.geom_size[geom][0]])[0])
            if terminated or truncated:
                break
        fractions.append(np.mean(moved) / np.mean(rolled))
    assert all(0.25 < f < 1.0 for f in fractions), fractions
    assert min(fractions) <= ROLLING_FRACTION + 0.2 and max(fractions) >= ROLLING_FRACTION - 0.2


def test_the_ladder_floor_on_a_command_includes_the_trot_floors():
    """A command run that tracks and stays level but whose diagonal pairs drift apart (49 % together,
    FootPlacementPI at 1 m/s before) misses the ladder's floor; the slip floor is the paper's 2 cm/s
    at its 2 s period and 5 cm/s on faster trots."""
    from benchmarks.bench_ladder import meets
    from quadtrot_env.evaluation import TROT_MAX_SLIP_FAST

    trot = {"min_swing_lift_mm": 48.0, "min_duty": 0.45, "max_duty": 0.6, "diagonal_agreement": 0.9}
    m = {"fell": 0.0, "physics_error": 0.0, "worst_error_over_tolerance": 0.5, "rms_roll_deg": 0.4}
    m |= {"rms_pitch_deg": 0.9, "stance_slip_median_mps": 0.04, "max_slip_mps": TROT_MAX_SLIP_FAST, **trot}
    assert meets("commands", m)
    assert not meets("commands", {**m, "diagonal_agreement": 0.49})
    assert not meets("commands", {**m, "min_duty": 0.39})
    assert not meets("commands", {**m, "stance_slip_median_mps": 0.06})
    assert meets("push", {**m, "diagonal_agreement": 0.49})  # the push and slope floors are unchanged
