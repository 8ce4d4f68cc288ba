"""Reference policies: SB3 predict interface, state handling, the real trot and the paper's floors.

The episode tests run the paper's 9 s protocol (about half a second each) and check the floors the
reference PI is documented to meet, from the simulator's own contacts and poses. Each controller
feature that a README number depends on is switched off once, and the number it protects breaks.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from controllers import OpenLoopTrot, PIAttitudeController, PIConfig
from controllers.pi_attitude import PI_STATE, _nominal_sway
from quadtrot_env.evaluation import run_episode, score_episode
from quadtrot_env.observation import OBS_SLICES, with_clock
from quadtrot_env.rotations import turn_back_yaw


@pytest.fixture(scope="module")
def env():
    return gym.make("QuadTrot-v0")


@pytest.fixture(scope="module")
def pi_metrics(env):
    return score_episode(env, PIAttitudeController(env), seed=0)


def _rolled(obs: np.ndarray, roll: float) -> np.ndarray:
    out = obs.copy()
    out[OBS_SLICES["gravity"]] = [0.0, -np.sin(roll), -np.cos(roll)]
    return out


def _at(env: gym.Env, obs: np.ndarray, t: float) -> np.ndarray:
    """``obs`` with the env's clock at episode time ``t`` (s), so that a controller whose state is at
    ``t`` takes it for this episode's."""
    core = env.unwrapped
    return with_clock(obs, t, core.config.stand_duration, core.gait.period)


def assert_real_trot(m: dict[str, float], max_slip: float = 0.02) -> None:
    """Every foot clears the floor in every swing, the pairs move together, stance feet hold."""
    assert not m["fell"]
    assert m["min_swing_lift_mm"] >= 30.0, m["min_swing_lift_mm"]
    assert m["min_duty"] >= 0.40 and m["max_duty"] <= 0.65, (m["min_duty"], m["max_duty"])
    assert m["diagonal_agreement"] >= 0.75, m["diagonal_agreement"]
    assert m["stance_slip_median_mps"] <= max_slip, m["stance_slip_median_mps"]
    assert m["swing_load_fraction"] < 0.03, m["swing_load_fraction"]  # no swing foot carries load


def test_open_loop_returns_zeros(env):
    policy = OpenLoopTrot(env)
    obs, _ = env.reset(seed=0)
    action, state = policy.predict(obs)
    assert action.shape == (12,) and not action.any() and state is None
    batch, _ = policy.predict(np.stack([obs, obs]))
    assert batch.shape == (2, 12)


def test_pi_predict_batches_and_resets_rows_on_episode_start(env):
    policy = PIAttitudeController(env)
    obs, _ = env.reset(seed=0)
    dt, cfg = env.unwrapped.dt, policy.config
    tilted = [np.stack([_at(env, _rolled(obs, 0.05), k * dt)] * 2) for k in range(3)]
    _, state = policy.predict(tilted[0], state=policy.initial_state(2))
    _, state = policy.predict(tilted[1], state=state)
    assert state.shape == (2, PI_STATE.size) and state[0, PI_STATE["integral"]][0] < 0  # -roll integrates negative
    _, reset = policy.predict(tilted[2], state=state, episode_start=np.array([True, False]))
    step = cfg.stand_gain_scale * cfg.ki * -0.05 * dt  # still in the stand-up: scaled gain
    assert reset[0, PI_STATE["integral"]][0] == pytest.approx(step)
    assert reset[1, PI_STATE["integral"]][0] == pytest.approx(3 * step)
    assert reset[0, PI_STATE["time"]][0] == pytest.approx(dt) and reset[1, PI_STATE["time"]][0] == pytest.approx(3 * dt)


def test_stand_up_gain_schedule_scales_the_loop_until_the_trot(env):
    """``stand_gain_scale`` scales the gains while standing up, and only then."""
    policy = PIAttitudeController(env, PIConfig(stand_gain_scale=0.3))
    obs = _rolled(env.reset(seed=0)[0], 0.1)
    cfg, dt, stand = policy.config, env.unwrapped.dt, env.unwrapped.config.stand_duration
    standing, trotting = policy.initial_state(1), policy.initial_state(1)
    trotting[0, PI_STATE["time"]] = stand
    _, standing = policy.predict(obs, state=standing)
    _, trotting = policy.predict(_at(env, obs, stand), state=trotting)
    assert standing[0, PI_STATE["integral"]][0] == pytest.approx(-0.3 * cfg.ki * 0.1 * dt)
    assert trotting[0, PI_STATE["integral"]][0] == pytest.approx(-cfg.ki * 0.1 * dt)


def test_paper_loop_integral_is_clamped(env):
    policy = PIAttitudeController(env, PIConfig.paper())
    obs = _rolled(env.reset(seed=0)[0], 0.1)
    state = policy.initial_state(1)
    for k in range(300):
        _, state = policy.predict(_at(env, obs, k * env.unwrapped.dt), state=state)
    assert state[0, PI_STATE["integral"]][0] == pytest.approx(-policy.config.max_correction)


def test_per_leg_integral_does_not_wind_up_past_the_stance_legs_lean(env):
    """A held tilt saturates the stance legs' lean at ``max_correction``; the integral stops there
    (back-calculation) instead of growing on, so the loop lets go as soon as the tilt does."""
    policy = PIAttitudeController(env)
    obs = _rolled(env.reset(seed=0)[0], 0.3)
    state = policy.initial_state(1)
    t0 = env.unwrapped.config.stand_duration + 0.05  # trotting, every foot on the ground
    state[0, PI_STATE["time"]] = t0
    cfg = policy.config
    for k in range(50):  # 0.5 s: unchecked, the integral would reach -ki·0.3·0.5 = -6 rad
        _, state = policy.predict(_at(env, obs, t0 + k * env.unwrapped.dt), state=state)
    touchdown = state[0, PI_STATE["touchdown"]].reshape(4, 2)[:, 0]
    u = cfg.kp * -0.3 + state[0, PI_STATE["integral"]][0]
    assert state[0, PI_STATE["integral"]][0] > -1.0
    assert u >= touchdown.max() - cfg.max_correction - 1e-9


@pytest.mark.parametrize("heading_error", [0.5, -0.5])
def test_heading_integral_is_clamped_both_ways(env, heading_error):
    """Anti-windup: a held heading error of either sign saturates the integral at ±max_yaw_rate."""
    policy = PIAttitudeController(env)
    obs = env.reset(seed=0)[0].copy()
    obs[OBS_SLICES["heading_error"]] = heading_error
    state = policy.initial_state(1)
    for k in range(2000):  # trotting from 1 s on, so the heading loop runs
        _, state = policy.predict(_at(env, obs, k * env.unwrapped.dt), state=state)
    limit = policy.config.max_yaw_rate
    assert state[0, PI_STATE["heading_integral"]][0] == pytest.approx(-np.sign(heading_error) * limit)


@pytest.mark.parametrize("config", [PIConfig(ki=0.0, heading_control=False, sway=False), PIConfig.paper()])
def test_compensation_levels_a_roll(env, config):
    """A positive roll (left side up) must lower the right feet and raise the left ones."""
    policy = PIAttitudeController(env, config)
    obs = _rolled(env.reset(seed=0)[0], 0.02)
    action, _ = policy.predict(obs, state=policy.initial_state(1))
    dz = action.reshape(4, 3)[:, 2]
    left, right = dz[[0, 2]], dz[[1, 3]]
    assert np.all(left > 0) and np.all(right < 0)


def test_pi_rejects_bad_config_and_obs(env):
    with pytest.raises(ValueError, match="kp"):
        PIConfig(kp=-1.0)
    with pytest.raises(ValueError, match="sway"):
        PIConfig(sway=1)
    with pytest.raises(ValueError, match="observation must have shape"):
        PIAttitudeController(env).predict(np.zeros(10))


def test_plain_predict_loop_without_state_matches_the_stateful_loop():
    """``a, _ = pi.predict(obs)`` (no state passed back, no episode_start) gives the same episode."""
    env = gym.make("QuadTrot-v0", episode_duration=3.0)
    stateful = run_episode(env, PIAttitudeController(env), seed=3)
    policy = PIAttitudeController(env)
    for _ in range(2):  # a second episode with the same controller starts afresh by itself
        obs, _ = env.reset(seed=3)
        rows = []
        while True:
            action, _ = policy.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            rows.append(info["base_pos"])
            if terminated or truncated:
                break
        np.testing.assert_array_equal(np.array(rows), stateful.base_pos)


def test_sb3_evaluate_policy_runs_classical_controllers():
    evaluation = pytest.importorskip("stable_baselines3.common.evaluation")
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(gym.make("QuadTrot-v0", episode_duration=1.5))
    mean, _std = evaluation.evaluate_policy(PIAttitudeController(env), env, n_eval_episodes=1)
    assert np.isfinite(mean) and mean > 0


def test_pi_trots_and_meets_the_paper_floors(env, pi_metrics):
    """The paper's experiment on one seed: a real trot with the body level, and the open loop drags."""
    m = pi_metrics
    assert_real_trot(m)
    assert m["max_abs_roll_deg"] <= 0.4 and m["max_abs_pitch_deg"] <= 1.0
    assert 0.72 <= m["forward_distance_m"] <= 0.88
    ol = score_episode(env, OpenLoopTrot(env), seed=0)
    assert not ol["fell"]
    assert ol["max_abs_roll_deg"] >= 2 * m["max_abs_roll_deg"]
    assert ol["max_abs_pitch_deg"] >= 2 * m["max_abs_pitch_deg"]
    assert ol["min_swing_lift_mm"] < 30.0 and ol["swing_load_fraction"] > 0.05  # its hind feet drag


@pytest.mark.slow
def test_pi_trots_on_the_menagerie_reference_model(reference_xml_path):
    """On the Menagerie model the trot is a little less certain (``benchmarks/bench_gait.py`` has the
    distribution): no fall on any of three seeds, and at least two meet every gait floor."""
    env = gym.make("QuadTrot-v0", xml_file=str(reference_xml_path))
    passed = 0
    for seed in (1, 2, 3):
        m = score_episode(env, PIAttitudeController(env), seed=seed)
        assert not m["fell"]
        try:
            assert_real_trot(m)
            passed += 1
        except AssertionError:
            pass
    assert passed >= 2


@pytest.mark.slow
@pytest.mark.parametrize("model", ["ours", "reference"])
def test_pi_trots_at_half_a_metre_per_second(model, request):
    kwargs = {"forward_speed": 0.5}
    if model == "reference":
        kwargs["xml_file"] = str(request.getfixturevalue("reference_xml_path"))
    env = gym.make("QuadTrot-v0", **kwargs)
    m = score_episode(env, PIAttitudeController(env), seed=0)
    assert_real_trot(m, max_slip=0.05)
    assert m["max_abs_roll_deg"] <= 2.0 and m["max_abs_pitch_deg"] <= 2.0
    assert m["mean_speed_mps"] > 0.4


def test_paper_plain_pi_drags_the_hind_feet_on_the_real_trot(env):
    """The paper's loop (one rotation for all four feet) presses a swing foot into the floor."""
    m = score_episode(env, PIAttitudeController(env, PIConfig.paper()), seed=0)
    assert m["min_swing_lift_mm"] < 30.0 and m["swing_load_fraction"] > 0.05 and m["diagonal_agreement"] < 0.5


def test_without_the_sway_the_trot_tips(env, pi_metrics):
    """The CoM over the support diagonal is what keeps the body level on two feet."""
    m = score_episode(env, PIAttitudeController(env, PIConfig(sway=False)), seed=0)
    assert m["max_abs_roll_deg"] > 2 * pi_metrics["max_abs_roll_deg"] or m["diagonal_agreement"] < 0.75


def test_sway_gain_scales_only_the_sideways_sway(env):
    full = PIAttitudeController(env, PIConfig(sway_gain=1.0)).sway
    scaled = PIAttitudeController(env).sway
    np.testing.assert_allclose(scaled.lateral, PIConfig().sway_gain * full.lateral)
    np.testing.assert_array_equal(scaled.fore_aft, full.fore_aft)


def test_the_sway_gain_keeps_the_body_on_its_line(env, pi_metrics):
    """The paper's Fig. 21 bound (2 cm of cycle-averaged sideways drift after t = 2 s) holds with the
    default sway gain; commanding the whole sway plan drifts further."""
    full = score_episode(env, PIAttitudeController(env, PIConfig(sway_gain=1.0)), seed=0)
    assert pi_metrics["max_sideways_m"] <= 0.02 < full["max_sideways_m"], (pi_metrics, full["max_sideways_m"])
    assert 0.72 <= pi_metrics["forward_distance_m"] <= 0.88


def test_heading_hold_keeps_the_heading(env, pi_metrics):
    m = score_episode(env, PIAttitudeController(env, PIConfig(heading_control=False)), seed=0)
    assert pi_metrics["heading_drift_deg"] < 0.5 * m["heading_drift_deg"]


def _stance_yaw_steps(env: gym.Env, config: PIConfig) -> float:
    """Mean |change| (deg) of the body's mean yaw from one diagonal stance to the next (each stance's
    mean over 40-90 % of its half period, from the second stance on)."""
    tr = run_episode(env, PIAttitudeController(env, config), seed=0)
    t, yaw, half = tr.time, tr.rpy[:, 2], tr.gait_period / 2
    starts = tr.stand_duration + half * np.arange(1, int((t[-1] - tr.stand_duration) / half))
    means = [yaw[(t > s + 0.4 * half) & (t < s + 0.9 * half)].mean() for s in starts]
    return float(np.mean(np.abs(np.diff(means))))


def test_compliance_feed_forward_stops_the_yaw_step_at_each_hand_over():
    """A loaded leg gives; on a diagonal pair the give turns the body over its feet, the other way on
    the other pair. Without any yaw feedback the body steps in yaw at every hand-over; the
    feed-forward of the give takes that step away."""
    env = gym.make("QuadTrot-v0", episode_duration=6.0)
    plain = _stance_yaw_steps(env, PIConfig(heading_control=False, compliance=False))
    fed = _stance_yaw_steps(env, PIConfig(heading_control=False))
    assert plain > 0.3 and fed < 0.3 * plain, (plain, fed)


def test_yaw_hold_keeps_the_yaw_within_the_paper_s_bound():
    """Stance legs turning the body back within a stance: the paper's Fig. 20 bound (0.67°) holds,
    and without the yaw hold (only the slow turning stride) the yaw swings further."""
    env = gym.make("QuadTrot-v0", episode_duration=5.0)
    held = score_episode(env, PIAttitudeController(env), seed=0)["max_yaw_change_deg"]
    loose = score_episode(env, PIAttitudeController(env, PIConfig(yaw_kp=0.0, yaw_kd=0.0)), seed=0)
    assert held <= 0.67 and held < 0.8 * loose["max_yaw_change_deg"], (held, loose["max_yaw_change_deg"])


def test_turn_back_yaw_is_the_transposed_yaw_rotation():
    theta, p = 0.3, np.array([[0.4, -0.2, -0.5]])
    c, s = np.cos(theta), np.sin(theta)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(turn_back_yaw(theta, p), p @ rz)


def test_the_catch_steps_into_a_fall(env):
    """With a lean beyond the deadband the falling side's swing foot is lowered, and only that one."""
    policy = PIAttitudeController(env, PIConfig(catch_deadband=0.0))
    t = env.unwrapped.config.stand_duration + 0.5  # pair LF+RH in the air
    state = policy.initial_state(1)
    state[0, PI_STATE["time"]] = t
    state[0, PI_STATE["in_air"]] = [1.0, 0.0, 0.0, 1.0]
    obs = _at(env, _rolled(env.reset(seed=0)[0], 0.0), t)
    lean = np.array([0.06, 0.0])  # the stance legs have turned the body 0.06 rad in roll since touch-down
    state[0, PI_STATE["integral"]] = lean
    caught, _ = policy.predict(obs, state=state.copy())
    still, _ = PIAttitudeController(env, PIConfig(catch_gain=0.0)).predict(obs, state=state.copy())
    dz = (caught - still).reshape(4, 3)[:, 2] * env.unwrapped.config.max_foot_offset
    # The stance legs turned the body left-side-up relative to them: the robot leans to its left, so
    # the left swing foot (LF) goes down by about lean × half the track; the right one is not raised.
    assert dz[0] == pytest.approx(-0.06 * 0.3, rel=0.2) and dz[3] == 0.0
    assert np.all(dz[[1, 2]] == 0.0)  # stance feet untouched


def test_the_sway_plan_is_the_one_of_the_env_s_own_model_and_gait(reference_xml_path, tmp_path):
    """The sway is cached per model and gait: a PI for another robot (even one of the same
    geometry, only a heavier trunk's CoM further forward) or gait gets its own plan."""
    import shutil

    from quadtrot_env.model import default_scene_path

    kwargs = {"domain_randomization": False}
    assets = shutil.copytree(default_scene_path().parent, tmp_path / "assets")
    robot = assets / "anymal_c.xml"
    robot.write_text(
        robot.read_text().replace('mass="19.2035" pos="0.0025 0 0.0502"', 'mass="25.0" pos="0.03 0 0.0502"')
    )
    ours = PIAttitudeController(gym.make("QuadTrot-v0", **kwargs)).sway
    heavier = PIAttitudeController(
        gym.make("QuadTrot-v0", xml_file=str(assets / default_scene_path().name), **kwargs)
    ).sway
    menagerie = PIAttitudeController(gym.make("QuadTrot-v0", xml_file=str(reference_xml_path), **kwargs)).sway
    faster = PIAttitudeController(gym.make("QuadTrot-v0", forward_speed=0.5, **kwargs)).sway
    env = gym.make("QuadTrot-v0", **kwargs)
    assert _nominal_sway(env.unwrapped) is _nominal_sway(gym.make("QuadTrot-v0", **kwargs).unwrapped)  # cached
    assert not np.allclose(ours.fore_aft, heavier.fore_aft) and not np.allclose(ours.lateral, menagerie.lateral)
    assert faster.period < ours.period


def _model_arrays(model) -> dict[str, np.ndarray]:
    return {n: getattr(model, n).copy() for n in dir(model) if isinstance(getattr(model, n, None), np.ndarray)}


DR_JOYSTICK = {"push_force": 400.0, "push_duration": 0.1, "push_interval": 3.0, "domain_randomization": True}


def test_nominal_model_is_the_model_as_built_whatever_the_episodes_wrote():
    """An episode writes its randomised trunk, friction and actuator gains into the single env's
    model (and ``mj_setConst`` the constants derived from them); ``nominal_model()`` is the model as
    built all the same, bit for bit, so what a controller plans from it does not depend on which
    episodes ran on the env before."""
    env = gym.make("QuadTrotJoystick-v0", **DR_JOYSTICK)
    core = env.unwrapped
    built = _model_arrays(core.nominal_model())
    env.reset(seed=1000)
    for _ in range(5):
        env.step(np.zeros(12))
    assert not np.array_equal(core.model.actuator_gainprm, built["actuator_gainprm"])  # the episode wrote
    after = _model_arrays(core.nominal_model())
    changed = [n for n in built if not np.array_equal(built[n], after[n])]
    assert not changed, changed


def test_a_pi_built_after_another_controller_ran_on_its_env_is_the_fresh_one(monkeypatch):
    """The in-training eval references (``rl_statistics.eval_references``) build the PI on the env
    the open loop just ran on: its sway plan, and so every step it takes, is the one of a PI built
    on a fresh env, bit for bit (the sway cache emptied before each, so each plans its own)."""
    from controllers import pi_attitude

    monkeypatch.setattr(pi_attitude, "_SWAY_CACHE", {})
    kwargs = {**DR_JOYSTICK, "base_policy": "trot", "episode_duration": 3.0}

    def episode(env, policy):
        obs, _ = env.reset(seed=1000)
        actions = []
        for _ in range(200):
            action, _ = policy.predict(obs, deterministic=True)
            actions.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        return np.array(actions)

    fresh_env = gym.make("QuadTrotJoystick-v0", **kwargs)
    fresh = PIAttitudeController(fresh_env)
    env = gym.make("QuadTrotJoystick-v0", **kwargs)
    episode(env, OpenLoopTrot(env))
    pi_attitude._SWAY_CACHE.clear()
    later = PIAttitudeController(env)
    assert np.array_equal(fresh.sway.lateral, later.sway.lateral)
    assert np.array_equal(fresh.sway.fore_aft, later.sway.fore_aft)
    assert np.array_equal(episode(fresh_env, fresh), episode(env, later))


def test_compliance_feed_forward_without_a_stance_depth_is_finite():
    """With ``stance_depth=0`` every stance foot carries its full share from touch-down on."""
    env = gym.make("QuadTrot-v0", stance_depth=0.0, episode_duration=1.5)
    pi = PIAttitudeController(env)
    obs, _ = env.reset(seed=0)
    for _ in range(150):
        action, _ = pi.predict(obs)
        assert np.all(np.isfinite(action))
        obs, *_ = env.step(action)
