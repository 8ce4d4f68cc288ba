"""The native vector env: robot i of a batch reset with seed s is the single env reset with s + i.

Equivalence is checked exactly (the tolerance of issue 13 is 1e-9; the batch is bit-identical):
observations, rewards, terminations, truncations and every info key, with random actions, through
autoresets, on every scenario family, in both autoreset modes. Then the Gymnasium vector API.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import controllers  # noqa: F401  (registers base_policy="pi")
import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from quadtrot_env.observation import OBS_SIZE
from quadtrot_env.vector import QuadTrotVectorEnv

SHORT = {"episode_duration": 0.5}  # 50 steps: autoresets within a short test


def run_side_by_side(kwargs: dict, n: int = 3, steps: int = 110, seed: int = 11, mode: str = "next_step", threads=None):
    """Step a batch of ``n`` and ``n`` single envs on the same random actions; compare everything."""
    venv = gym.make_vec("QuadTrot-v0", num_envs=n, autoreset_mode=mode, num_threads=threads, **kwargs)
    envs = [gym.make("QuadTrot-v0", **kwargs) for _ in range(n)]
    obs, infos = venv.reset(seed=seed)
    singles = [env.reset(seed=seed + i) for i, env in enumerate(envs)]
    np.testing.assert_array_equal(obs, np.array([o for o, _ in singles]))
    for i, (_, info) in enumerate(singles):
        for key, value in info.items():
            assert infos[f"_{key}"][i] and infos[key][i] == value
    rng = np.random.default_rng(0)
    pending, resets = np.zeros(n, dtype=bool), 0
    for k in range(steps):
        actions = rng.uniform(-1, 1, (n, 12))
        obs, reward, terminated, truncated, infos = venv.step(actions)
        for i, env in enumerate(envs):
            if mode == "next_step" and pending[i]:  # next-step autoreset
                o, info = env.reset()
                r, te, tr = 0.0, False, False
                resets += 1
            else:
                o, r, te, tr, info = env.step(actions[i])
                if mode == "same_step" and (te or tr):
                    np.testing.assert_array_equal(infos["final_obs"][i], o)
                    _assert_info(infos["final_info"], i, info, f"step {k}, robot {i}, final")
                    o, info = env.reset()
                    resets += 1
            np.testing.assert_array_equal(obs[i], o, err_msg=f"step {k}, robot {i}")
            assert (reward[i], terminated[i], truncated[i]) == (r, te, tr), f"step {k}, robot {i}"
            _assert_info(infos, i, info, f"step {k}, robot {i}")
        pending = terminated | truncated
    venv.close()
    return resets


def _assert_info(infos: dict, i: int, info: dict, where: str) -> None:
    for key, value in info.items():
        assert infos[f"_{key}"][i], f"{where}: {key} missing"
        np.testing.assert_array_equal(infos[key][i], value, err_msg=f"{where}: {key}")
    extra = [k for k in infos if not k.startswith(("_", "final")) and infos[f"_{k}"][i] and k not in info]
    assert not extra, f"{where}: extra keys {extra}"


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"scenario": "push"}, {"scenario": "payload"}, {"domain_randomization": True}],
    ids=["flat", "push", "payload", "domain_randomization"],
)
def test_robot_i_is_the_single_env_of_seed_s_plus_i(kwargs):
    assert run_side_by_side({**kwargs, **SHORT}) >= 3  # every robot went through an autoreset


@pytest.mark.parametrize(
    "kwargs",
    [
        {"base_policy": "pi", "scenario": "push"},
        {"scenario": "noisy_imu", "payload_mass": 5.0},
        {"scenario": "rough"},
        {"scenario": "friction", "imu_latency": 0.016, "yaw_rate": 0.3},
    ],
    ids=["pi_residual", "noisy_imu", "rough_terrain", "friction_latency_turn"],
)
def test_every_scenario_knob_runs_per_robot(kwargs):
    run_side_by_side({**kwargs, **SHORT}, steps=70)


def test_mixed_cases_draw_per_robot_like_the_single_env():
    mixed = {"scenario": "push", "push_interval": 0.2, "payload_mass": 10.0, "payload_offset": 0.1}
    mixed |= {"push_probability": 0.5, "payload_probability": 0.5, "episode_duration": 1.6}
    cases = set()
    for seed in range(11, 15):  # the robots' first episodes
        env = gym.make("QuadTrot-v0", **mixed).unwrapped
        env.reset(seed=seed)
        cases.add((int(env.pipeline.push_counts[0]), float(env.model.body_mass[env.world.ids.base_body])))
    assert len(cases) == 4  # pushes or not, payload or not: all four cases in the batch
    assert run_side_by_side(mixed, n=4, steps=170) >= 4


def test_same_step_autoreset_reports_final_obs_and_info():
    assert run_side_by_side({"domain_randomization": True, "scenario": "push", **SHORT}, mode="same_step") >= 3


def test_thread_count_does_not_change_a_step():
    """mujoco.batch is bit-identical to a loop at any thread count; so is the whole step."""
    run_side_by_side({"domain_randomization": True, **SHORT}, n=4, steps=60, threads=2)
    a = gym.make_vec("QuadTrot-v0", num_envs=5, num_threads=1, scenario="push")
    b = gym.make_vec("QuadTrot-v0", num_envs=5, num_threads=2, scenario="push")
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])
    rng = np.random.default_rng(1)
    for _ in range(40):
        actions = rng.uniform(-1, 1, (5, 12))
        np.testing.assert_array_equal(a.step(actions)[0], b.step(actions)[0])


def test_make_vec_returns_the_native_vector_env_with_the_single_spaces():
    envs = gym.make_vec("QuadTrot-v0", num_envs=4, vectorization_mode="vector_entry_point", scenario="push")
    single = gym.make("QuadTrot-v0", scenario="push")
    assert isinstance(envs, QuadTrotVectorEnv) and isinstance(envs, gym.vector.VectorEnv)
    assert not isinstance(envs, gym.vector.SyncVectorEnv | gym.vector.AsyncVectorEnv)
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (4, OBS_SIZE) and envs.action_space.shape == (4, 12)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert envs.spec.id == "QuadTrot-v0" and envs.spec.kwargs["scenario"] == "push"
    obs, infos = envs.reset(seed=0)
    assert envs.observation_space.contains(obs) and set(infos) == {"time", "_time", "physics_error", "_physics_error"}
    obs, reward, terminated, truncated, infos = envs.step(envs.action_space.sample())
    assert reward.dtype == np.float64 and terminated.dtype == truncated.dtype == np.bool_
    single.reset(seed=0)
    _, _, _, _, info = single.step(np.zeros(12))
    assert {k for k in infos if not k.startswith("_")} == set(info)
    envs.close()


def test_seeds_list_none_and_reset_mask():
    envs = gym.make_vec("QuadTrot-v0", num_envs=3)
    single = gym.make("QuadTrot-v0", domain_randomization=True)
    a, _ = envs.reset(seed=[7, 3, 9])
    for i, s in enumerate((7, 3, 9)):
        np.testing.assert_array_equal(a[i], gym.make("QuadTrot-v0").reset(seed=s)[0])
    for _ in range(5):
        envs.step(np.zeros((3, 12)))
    mask = np.array([False, True, False])
    obs, infos = envs.reset(seed=[None, 3, None], options={"reset_mask": mask})
    np.testing.assert_array_equal(obs[1], a[1])  # robot 1 back at its seed-3 start
    assert not np.array_equal(obs[0], a[0])  # robot 0 kept walking
    assert list(infos["_time"]) == [False, True, False]
    envs.reset()  # no seed: each robot's generator goes on
    with pytest.raises(ValueError, match="num_envs=3"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    assert single.unwrapped.config.domain_randomization


def test_bad_actions_and_arguments_raise():
    envs = gym.make_vec("QuadTrot-v0", num_envs=2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 12\)"):
        envs.step(np.zeros((3, 12)))
    actions = np.zeros((2, 12))
    actions[1, 4] = np.nan
    with pytest.raises(ValueError, match=r"actions\[1, 4\]"):
        envs.step(actions)
    with pytest.raises(TypeError, match="unknown QuadTrot-v0 argument"):
        gym.make_vec("QuadTrot-v0", num_envs=2, gait_perod=2.0)
    with pytest.raises(ValueError, match="autoreset_mode"):
        QuadTrotVectorEnv(num_envs=2, autoreset_mode="disabled")
    with pytest.raises(ValueError, match="render"):
        QuadTrotVectorEnv(num_envs=2, render_mode="rgb_array")


def test_max_episode_steps_truncates_earlier():
    envs = gym.make_vec("QuadTrot-v0", num_envs=2, max_episode_steps=20)
    envs.reset(seed=0)
    truncated = [envs.step(np.zeros((2, 12)))[3].all() for _ in range(20)]
    assert truncated == [False] * 19 + [True]


def test_pi_reference_runs_on_the_batch():
    """The PI reference is numpy over rows: one call for the whole batch walks every robot."""
    from controllers import PIAttitudeController

    envs = gym.make_vec("QuadTrot-v0", num_envs=3, scenario="push")
    pi = PIAttitudeController(envs)
    single = gym.make("QuadTrot-v0", scenario="push")
    single_pi = PIAttitudeController(single)
    obs, _ = envs.reset(seed=4)
    o, _ = single.reset(seed=5)
    state, start = None, np.ones(3, dtype=bool)
    s_state = None
    for k in range(150):
        actions, state = pi.predict(obs, state, start)
        start[:] = False
        a1, s_state = single_pi.predict(o, s_state, np.array([k == 0]))
        obs, *_ = envs.step(actions)
        o, *_ = single.step(a1)
        np.testing.assert_array_equal(obs[1], o)  # robot 1 = seed 5


def test_per_robot_yaw_rate_commands():
    """set_yaw_rates gives each robot its own turn: robot i is the single env made with its yaw rate
    in the batch's gait."""
    rates = [0.0, 0.3, -0.25]
    envs = gym.make_vec("QuadTrot-v0", num_envs=3, **SHORT)
    envs.set_yaw_rates(rates)
    batch_gait = {"gait_period": 2.0, "step_length": 0.1}  # a yaw rate alone would pick its own cadence
    singles = [gym.make("QuadTrot-v0", yaw_rate=r, **batch_gait, **SHORT) for r in rates]
    obs, _ = envs.reset(seed=2)
    np.testing.assert_array_equal(envs.commands[:, 2], rates)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=2 + i)[0])
    rng = np.random.default_rng(3)
    pending = np.zeros(3, dtype=bool)
    for k in range(80):  # into the trot, and through an autoreset
        actions = rng.uniform(-0.5, 0.5, (3, 12))
        obs, reward, terminated, truncated, _ = envs.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:
                o, r = env.reset()[0], 0.0
            else:
                o, r, *_ = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o, err_msg=f"step {k}, robot {i}")
            assert reward[i] == r
        pending = terminated | truncated
    with pytest.raises(ValueError, match="yaw_rate"):
        envs.set_yaw_rates(2.0)


def test_set_commands_takes_integer_ids_or_a_bool_mask_and_refuses_the_rest():
    envs = gym.make_vec("QuadTrot-v0", num_envs=4)
    envs.set_commands([0.2, 0.0, 0.0], ids=np.array([False, False, True, False]))
    envs.reset(seed=0)
    np.testing.assert_array_equal(envs.commands[:, 0], [0.1, 0.1, 0.2, 0.1])  # only robot 2
    envs.set_commands([0.3, 0.0, 0.0], ids=[np.int64(3)])
    envs.set_yaw_rates(0.25, ids=np.array([True, False, False, False]))
    envs.reset(seed=0)
    np.testing.assert_array_equal(envs.commands[:, 0], [0.1, 0.1, 0.2, 0.3])
    np.testing.assert_array_equal(envs.commands[:, 2], [0.25, 0.0, 0.0, 0.0])
    for bad, match in (
        ([1.9], "integer robot ids or a bool mask"),
        ([4], r"\[0, 3\]"),
        ([-1], r"\[0, 3\]"),
        (np.array([True, False]), r"shape \(4,\)"),
        ([[0, 1]], "integer robot ids"),
    ):
        with pytest.raises(ValueError, match=match):
            envs.set_commands([0.2, 0.0, 0.0], ids=bad)
        with pytest.raises(ValueError, match=match):
            envs.set_yaw_rates(0.1, ids=bad)
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        envs.set_commands(0.2)  # one number is not a command
    with pytest.raises(ValueError, match=r"\(2, 3\)"):
        envs.set_commands(np.zeros((3, 3)), ids=[0, 1])
    with pytest.raises(ValueError, match="yaw_rate must be one value"):
        envs.set_yaw_rates([0.1, 0.2], ids=[0, 1, 2])


def test_reset_takes_numpy_seeds_and_refuses_others():
    envs = gym.make_vec("QuadTrot-v0", num_envs=2)
    a, _ = envs.reset(seed=np.int64(3))
    b, _ = envs.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    c, _ = envs.reset(seed=[np.int32(3), 4])
    np.testing.assert_array_equal(a, c)
    for bad in (1.5, "3", True, [1, 2.5]):
        with pytest.raises(ValueError, match="seed must be an integer"):
            envs.reset(seed=bad)


def test_num_envs_must_be_a_positive_integer():
    assert QuadTrotVectorEnv(num_envs=np.int64(2)).num_envs == 2
    for bad in (True, 0, 2.0, "2"):
        with pytest.raises(ValueError, match="num_envs must be an integer >= 1"):
            QuadTrotVectorEnv(num_envs=bad)


def test_step_before_reset_and_after_close_raise():
    envs = gym.make_vec("QuadTrot-v0", num_envs=2)
    with pytest.raises(RuntimeError, match="before reset"):
        envs.step(np.zeros((2, 12)))
    envs.reset(seed=0)
    envs.step(np.zeros((2, 12)))
    envs.close()
    with pytest.raises(RuntimeError, match="closed"):
        envs.step(np.zeros((2, 12)))
    with pytest.raises(RuntimeError, match="closed"):
        envs.reset(seed=0)
