"""Residual modes on the joystick: ``base_policy`` = ``"trot"``, ``"pi"``, ``"foot-placement"``.

A zero action on ``base_policy=X`` must be controller X itself, run outside the env on the plain
trot (``base_policy="trot"``), on the single env and on its native vector env; and each mode trains
(a tiny SB3 PPO run on the native batch).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import controllers  # noqa: F401  (registers base_policy="pi" and "foot-placement")
from controllers import FootPlacementPI, OpenLoopTrot, PIAttitudeController
from quadtrot_env import JOYSTICK_ENV_ID
from quadtrot_env.base_policy import base_policy_names
from quadtrot_env.observation import OBS_SLICES

CONTROLLERS = {"trot": OpenLoopTrot, "pi": PIAttitudeController, "foot-placement": FootPlacementPI}
KWARGS = {"episode_duration": 3.0, "command_interval": 1.0}  # three commands after the stand-up
STEPS = 300  # the whole episode: the stand-up, then three command changes
SEED = 11


def _state(obs: np.ndarray) -> np.ndarray:
    """The observation without ``last_action`` (the agent's own action, 0 here, the controller's there)."""
    keep = np.ones(obs.shape[-1], dtype=bool)
    keep[OBS_SLICES["last_action"]] = False
    return obs[..., keep]


def test_every_residual_mode_is_registered():
    assert set(CONTROLLERS) <= set(base_policy_names())


@pytest.mark.parametrize("base", list(CONTROLLERS))
def test_a_zero_residual_is_the_controller_itself_on_the_joystick(base):
    residual = gym.make(JOYSTICK_ENV_ID, base_policy=base, **KWARGS)
    plain = gym.make(JOYSTICK_ENV_ID, **KWARGS)
    controller = CONTROLLERS[base](plain)
    obs_r, _ = residual.reset(seed=SEED)
    obs_p, _ = plain.reset(seed=SEED)
    np.testing.assert_array_equal(residual.unwrapped.command_schedule, plain.unwrapped.command_schedule)
    for k in range(STEPS):
        action, _ = controller.predict(obs_p)
        obs_r, _, term_r, trunc_r, info_r = residual.step(np.zeros(12))
        obs_p, _, term_p, trunc_p, info_p = plain.step(action)
        np.testing.assert_array_equal(_state(obs_r), _state(obs_p), err_msg=f"step {k}")
        np.testing.assert_array_equal(residual.unwrapped.data.ctrl, plain.unwrapped.data.ctrl, err_msg=f"step {k}")
        np.testing.assert_array_equal(info_r["foot_pos"], info_p["foot_pos"])
        assert not np.any(obs_r[OBS_SLICES["last_action"]])  # the agent's own (zero) action
        assert (term_r, trunc_r) == (term_p, trunc_p)
    assert trunc_r and not term_r  # the whole episode, no fall
    if base != "trot":  # the controller under the residual does steer (open loop drifts off the command)
        assert not np.array_equal(residual.unwrapped.data.qpos, _open_loop_qpos())


def _open_loop_qpos() -> np.ndarray:
    env = gym.make(JOYSTICK_ENV_ID, **KWARGS)
    env.reset(seed=SEED)
    for _ in range(STEPS):
        env.step(np.zeros(12))
    return env.unwrapped.data.qpos.copy()


@pytest.mark.parametrize("base", ["pi", "foot-placement"])
def test_a_zero_residual_is_the_controller_itself_on_the_vector_env(base):
    n = 3
    residual = gym.make_vec(
        JOYSTICK_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", base_policy=base, **KWARGS
    )
    plain = gym.make_vec(JOYSTICK_ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **KWARGS)
    controller = CONTROLLERS[base](plain)
    obs_r, _ = residual.reset(seed=SEED)
    obs_p, _ = plain.reset(seed=SEED)
    for k in range(150):
        actions, _ = controller.predict(obs_p)
        obs_r, *_, info_r = residual.step(np.zeros((n, 12)))
        obs_p, *_, info_p = plain.step(actions)
        np.testing.assert_array_equal(_state(obs_r), _state(obs_p), err_msg=f"step {k}")
        np.testing.assert_array_equal(info_r["foot_pos"], info_p["foot_pos"])
    single = gym.make(JOYSTICK_ENV_ID, base_policy=base, **KWARGS)  # robot i is the single env of seed s + i
    obs, _ = single.reset(seed=SEED + 2)
    for _ in range(150):
        obs, *_ = single.step(np.zeros(12))
    np.testing.assert_array_equal(obs, obs_r[2])


@pytest.mark.parametrize("base", list(CONTROLLERS))
def test_each_residual_mode_trains_on_the_native_batch(base):
    """A tiny PPO run (2 robots × 64 steps × 2 updates) on the joystick's batch, then its policy acts."""
    sb3 = pytest.importorskip("stable_baselines3")
    from quadtrot_env.sb3 import BatchVecEnv

    venv = BatchVecEnv(2, {"base_policy": base, "episode_duration": 1.5}, env_id=JOYSTICK_ENV_ID)
    reference = venv.venv.pipeline.reference
    assert (reference is None) if base == "trot" else type(reference) is CONTROLLERS[base]
    model = sb3.PPO("MlpPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
    rewards = venv.last_infos  # the batch's last step's info, every reward term finite
    assert all(np.all(np.isfinite(v)) for k, v in rewards.items() if k.startswith("reward_"))
    env = gym.make(JOYSTICK_ENV_ID, base_policy=base, episode_duration=1.5)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, _, _ = env.step(action)
        assert np.isfinite(reward) and not terminated


def test_domain_randomisation_and_pushes_train_on_the_joystick_residual():
    """The robustness knobs of ``QuadTrot-v0`` on the joystick, under a residual: each episode draws
    its own trunk mass, and 400 N pushes land on the trunk every 3 s of trot."""
    kwargs = {"domain_randomization": True, "push_force": 400.0, "push_duration": 0.1, "push_interval": 3.0}
    env = gym.make(JOYSTICK_ENV_ID, base_policy="foot-placement", episode_duration=5.0, **kwargs)
    u = env.unwrapped
    masses, pushed = set(), 0
    for seed in range(3):
        env.reset(seed=seed)
        masses.add(float(u.model.body_mass[u.world.ids.base_body]))
        assert u.pipeline.push_counts[0] == 1  # one push in the 4 s of trot
        for _ in range(500):
            env.step(np.zeros(12))
            pushed += bool(np.any(u.data.xfrc_applied[u.world.ids.base_body, :3]))
    assert len(masses) == 3 and pushed == 3 * 10  # 0.1 s = 10 steps of push per episode
