"""The classical controllers notice misuse: a new episode without ``episode_start``, an env other
than the one they were built for, and inputs they cannot use (issue 35, items 4-6)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401  (registers the envs)
from controllers import FootPlacementPI, PIAttitudeController
from quadtrot_env.observation import OBS_SLICES

CONTROLLERS = [PIAttitudeController, FootPlacementPI]
SHORT = {"episode_duration": 1.6}
"""Episodes of 160 steps: the stand-up and most of a gait period."""


def _episode_actions(env: gym.Env, policy, seed: int, state=None) -> tuple[list[np.ndarray], np.ndarray]:
    """One episode with the state passed back and no ``episode_start`` (the README tour's loop)."""
    obs, _ = env.reset(seed=seed)
    actions = []
    while True:
        action, state = policy.predict(obs, state=state)
        actions.append(action)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            return actions, state


def _steps_until_error(env: gym.Env, policy, steps: int) -> tuple[int, str]:
    """Run ``policy`` on ``env`` (state passed back) until ``predict`` raises a ValueError: the
    step it raised at and its message; fails the test if it never does within ``steps``."""
    obs, _ = env.reset(seed=0)
    state = None
    for k in range(steps):
        try:
            action, state = policy.predict(obs, state=state)
        except ValueError as error:
            return k, str(error)
        obs, *_ = env.step(action)
    pytest.fail(f"no ValueError within {steps} steps")


# --- item 4: a new episode is noticed -----------------------------------------------------------


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_passing_the_state_back_across_episodes_starts_each_afresh(controller):
    """The README's loop over two episodes, without ``episode_start``: the second episode is the
    first one again, not one that starts from the first's integral and clock."""
    env = gym.make("QuadTrot-v0", **SHORT)
    policy = controller(env)
    first, state = _episode_actions(env, policy, seed=2)
    second, _ = _episode_actions(env, policy, seed=2, state=state)
    np.testing.assert_array_equal(np.array(second), np.array(first))


def test_new_episodes_are_noticed_per_robot():
    """Two robots in one batch whose episodes end at different steps: each row starts afresh at its
    own reset, as a controller of its own told by ``episode_start`` does."""
    envs = [gym.make("QuadTrot-v0", episode_duration=d) for d in (1.3, 1.6)]
    batched = PIAttitudeController(envs[0])
    alone = [PIAttitudeController(e) for e in envs]
    obs = np.stack([e.reset(seed=i)[0] for i, e in enumerate(envs)])
    state, alone_state = None, [None, None]
    starts = [True, True]
    for _ in range(220):  # robot 0 resets at step 130, robot 1 at 160
        actions, state = batched.predict(obs, state=state)
        for i, env in enumerate(envs):
            own, alone_state[i] = alone[i].predict(obs[i], alone_state[i], np.array([starts[i]]))
            np.testing.assert_allclose(actions[i], own, rtol=0, atol=1e-12)
            obs[i], _, terminated, truncated, _ = env.step(actions[i])
            starts[i] = terminated or truncated
            if starts[i]:
                obs[i] = env.reset(seed=10 + i)[0]


def test_the_vector_env_with_autoreset_needs_no_episode_start():
    """On the native vector env with autoreset, passing the state back alone walks the robots'
    second episodes as passing ``episode_start`` does."""

    def run(with_starts: bool) -> np.ndarray:
        envs = gym.make_vec("QuadTrot-v0", num_envs=2, autoreset_mode="same_step", episode_duration=1.2)
        policy = PIAttitudeController(envs)
        obs, _ = envs.reset(seed=7)
        state, start, actions = None, np.ones(2, dtype=bool), []
        for _ in range(200):
            action, state = policy.predict(obs, state, start if with_starts else None)
            actions.append(action)
            obs, _, terminated, truncated, _ = envs.step(action)
            start = terminated | truncated
        envs.close()
        return np.array(actions)

    np.testing.assert_array_equal(run(with_starts=False), run(with_starts=True))


def test_next_step_autoreset_starts_afresh_at_the_reset_observation():
    """With the vector env's default ``next_step`` autoreset, the step after an episode ends returns
    the reset observation (its action ignored by the env): passing the state back alone, or with
    ``episode_start`` set on the final observation, both start afresh there; only the ignored
    actions on the final observations differ."""

    def run(with_starts: bool) -> tuple[np.ndarray, np.ndarray]:
        envs = gym.make_vec("QuadTrot-v0", num_envs=2, episode_duration=1.2)
        policy = FootPlacementPI(envs)
        obs, _ = envs.reset(seed=7)
        state, start, actions, ignored = None, np.ones(2, dtype=bool), [], []
        done = np.zeros(2, dtype=bool)
        for _ in range(200):
            action, state = policy.predict(obs, state, start if with_starts else None)
            actions.append(action)
            ignored.append(done)
            obs, _, terminated, truncated, _ = envs.step(action)
            done = terminated | truncated
            start = done
        envs.close()
        return np.array(actions), np.array(ignored)

    (alone, ignored), (started, _) = run(with_starts=False), run(with_starts=True)
    assert ignored.any(axis=0).all()  # both robots went through a reset
    np.testing.assert_array_equal(alone[~ignored], started[~ignored])


# --- item 5: a controller on the wrong env says so ----------------------------------------------


def test_a_controller_on_another_control_step_says_so_at_its_first_step():
    """Built for frame_skip=5 (10 ms), run at frame_skip=2 (4 ms): the stand-up progress of the
    second observation shows it."""
    policy = PIAttitudeController(gym.make("QuadTrot-v0"))
    step, message = _steps_until_error(gym.make("QuadTrot-v0", frame_skip=2), policy, steps=10)
    assert step == 1
    assert "stand-up progress 0.004" in message and "expected 0.01" in message, message
    assert "control step" in message


def test_a_controller_on_another_gait_period_says_so_at_its_first_trot_step():
    """Built for the paper's 2 s trot, run on a 1.6 s one (same control step, a command its gait
    reaches): the gait phase of the second trotting observation shows it."""
    env = gym.make("QuadTrot-v0", gait_period=1.6)
    policy = PIAttitudeController(gym.make("QuadTrot-v0"))
    step, message = _steps_until_error(env, policy, steps=200)
    stand_steps = round(env.unwrapped.config.stand_duration / env.unwrapped.dt)
    assert step == stand_steps + 1
    assert "gait phase" in message and "period 2 s" in message, message


def test_foot_placement_on_a_faster_command_says_so_when_the_command_shows():
    """FootPlacementPI built on the default env and run at 1 m/s: the first trotting observation
    carries a command the 2 s gait cannot stride."""
    env = gym.make("QuadTrot-v0", forward_speed=1.0)
    policy = FootPlacementPI(gym.make("QuadTrot-v0"))
    step, message = _steps_until_error(env, policy, steps=200)
    assert step == round(env.unwrapped.config.stand_duration / env.unwrapped.dt)
    assert "command" in message and "(1.0, 0.0, 0.0)" in message, message


def test_the_checks_let_the_joystick_and_changed_commands_through():
    """Commands that change within an episode (the joystick), or per robot between episodes
    (``set_commands``), on the gait the controller was built on, are the env it was built for."""
    joystick = gym.make("QuadTrotJoystick-v0", episode_duration=3.0, command_interval=0.5)
    policy = FootPlacementPI(joystick)
    for seed in (0, 1):
        _episode_actions(joystick, policy, seed)
    envs = gym.make_vec("QuadTrot-v0", num_envs=2, autoreset_mode="same_step", episode_duration=1.2)
    envs.unwrapped.set_commands(np.array([[0.0, 0.05, 0.1], [0.15, 0.0, -0.1]]))
    policy = FootPlacementPI(envs)
    obs, _ = envs.reset(seed=0)
    state = None
    for _ in range(150):
        action, state = policy.predict(obs, state)
        obs, *_ = envs.step(action)


# --- item 6: inputs the controllers cannot use ---------------------------------------------------


def test_a_zero_foot_offset_scale_is_refused():
    with pytest.raises(ValueError, match=r"max_foot_offset must be a finite number in \(0, 0.5\] m; got 0.0"):
        gym.make("QuadTrot-v0", max_foot_offset=0.0)


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_non_finite_observation_is_refused_by_name(controller):
    env = gym.make("QuadTrot-v0")
    policy = controller(env)
    obs, _ = env.reset(seed=0)
    bad = obs.copy()
    bad[OBS_SLICES["gravity"].start + 1] = np.nan
    bad[OBS_SLICES["joint_vel"].start + 2] = np.inf
    with pytest.raises(ValueError, match=r"gravity\[1\]=nan.*joint_vel\[2\]=inf"):
        policy.predict(bad)
    with pytest.raises(ValueError, match=r"robot 1: gravity\[1\]=nan"):
        policy.predict(np.stack([obs, bad]), state=policy.initial_state(2))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_a_bad_state_is_refused_with_the_shape_it_needs(controller):
    env = gym.make("QuadTrot-v0")
    policy = controller(env)
    obs, _ = env.reset(seed=0)
    size = policy.state_size
    with pytest.raises(ValueError, match=rf"state must have shape \(1, {size}\); got \(2, {size}\)"):
        policy.predict(obs, state=policy.initial_state(2))
    with pytest.raises(ValueError, match=rf"state must have shape \(2, {size}\); got \({size - 1},\)"):
        policy.predict(np.stack([obs, obs]), state=np.zeros(size - 1))
    state = policy.initial_state(1)
    state[0, policy.layout["time"]] = np.nan
    with pytest.raises(ValueError, match=r"state has non-finite entries: robot 0: time=nan"):
        policy.predict(obs, state=state)
    with pytest.raises(ValueError, match=r"episode_start must have shape \(2,\); got \(3,\)"):
        policy.predict(np.stack([obs, obs]), state=policy.initial_state(2), episode_start=np.ones(3, dtype=bool))
