"""The studies in ``benchmarks/`` run their episodes through the benchmark runner
(:mod:`quadtrot_env.benchmark`): a runner episode scores as the plain loop does, bit for bit, a
classical controller's settings reach it, and the scripts' own measures read what the env set.
Short episodes: seconds in all."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401  (registers the envs)
from benchmarks import bench_ladder
from controllers import FootPlacementConfig, FootPlacementPI, PIAttitudeController, PIConfig
from quadtrot_env.benchmark import policies
from quadtrot_env.benchmark.episodes import Episode
from quadtrot_env.benchmark.runner import run_episodes
from quadtrot_env.evaluation import Trajectory, episode_metrics, run_episode

SHORT = {"forward_speed": 0.5, "episode_duration": 1.6}
"""A short trot (the stand-up and half a second of trot) at 0.5 m/s."""
FOOT_PLACEMENT = {"raibert_gain": 0.1, "max_placement": 0.06, "recovery": {"brace_step_out": 0.08}}
"""FootPlacementConfig changes, nested ones too, that act on :data:`SHORT`."""


def plain(kwargs: dict[str, Any], make: Callable[[gym.Env], Any], seeds: list[int]) -> list[Trajectory]:
    """The loop the scripts ran before: one env, one controller, an episode per seed in turn."""
    env = gym.make("QuadTrot-v0", **kwargs)
    try:
        policy = make(env)
        return [run_episode(env, policy, s) for s in seeds]
    finally:
        env.close()


def same(runner: dict[str, float], direct: dict[str, float]) -> bool:
    """``direct``'s metrics all in ``runner``'s, bit for bit (as JSON text, where NaN equals NaN)."""
    return json.dumps({k: runner[k] for k in direct}) == json.dumps(direct)


@pytest.mark.parametrize(
    ("target", "changes", "make"),
    [
        ("pi", {"sway_gain": 0.88}, lambda env: PIAttitudeController(env, PIConfig(sway_gain=0.88))),
        (
            "foot-placement",
            FOOT_PLACEMENT,
            lambda env: FootPlacementPI(env, FootPlacementConfig.from_dict(FOOT_PLACEMENT)),
        ),
    ],
)
def test_a_configured_controller_scores_as_the_plain_loop(target: str, changes: dict, make: Callable) -> None:
    """Over two seeds: one env reused in turn (the scripts' old loop) against a fresh runner episode each."""
    spec = policies.classical(target, changes)
    todo = [Episode(f"k{s}", spec, "c", "QuadTrot-v0", SHORT, s, "survive", trajectory=True) for s in (3, 4)]
    records = run_episodes(todo, progress=False)
    for record, traj in zip(records, plain(SHORT, make, [3, 4]), strict=True):
        assert same(record["metrics"], episode_metrics(traj))
        assert np.array_equal(record["trajectory"].rpy, traj.rpy)
    defaults = run_episodes(
        [Episode("d", policies.classical(target), "c", "QuadTrot-v0", SHORT, 3, "survive")], progress=False
    )
    assert not same(defaults[0]["metrics"], episode_metrics(plain(SHORT, make, [3])[0]))  # the settings act


@pytest.mark.parametrize(
    ("env_id", "kwargs"),
    [
        ("QuadTrot-v0", {**SHORT, "push_force": 600.0, "push_duration": 0.1, "push_interval": 0.5}),
        ("QuadTrotJoystick-v0", {"episode_duration": 1.6, "domain_randomization": True}),
    ],
)
def test_a_batch_keeps_each_robot_s_whole_trajectory(env_id: str, kwargs: dict[str, Any]) -> None:
    """The studies read whole trajectories (the pushes too) from batches: every field equals the
    single env's, bit for bit, for seeds out of order."""
    spec = policies.classical("foot-placement")
    todo = [Episode(f"k{s}", spec, "c", env_id, kwargs, s, "survive", trajectory=True) for s in (9, 3, 4)]
    single = run_episodes(todo, progress=False)
    batched = run_episodes(todo, progress=False, batch=True)
    for a, b in zip(single, batched, strict=True):
        for f in dataclasses.fields(Trajectory):
            x, y = getattr(a["trajectory"], f.name), getattr(b["trajectory"], f.name)
            assert np.array_equal(np.asarray(x), np.asarray(y)), f.name
    assert len(single[0]["trajectory"].push_starts) == (1 if env_id == "QuadTrot-v0" else 0)  # 0.6 s of trot


def test_bad_settings_are_refused_before_any_episode() -> None:
    with pytest.raises(ValueError, match="no_such_gain"):
        policies.classical("pi", {"no_such_gain": 1.0})
    with pytest.raises(ValueError, match="no settings"):
        policies.classical("open-loop", {"kp": 1.0})
    with pytest.raises(ValueError, match="one of"):
        policies.classical("agent.zip")
    with pytest.raises(ValueError, match="unique"):
        run_episodes([Episode("k", policies.classical("pi"), "c", "QuadTrot-v0", SHORT, s, "survive") for s in (1, 2)])


@pytest.mark.parametrize("kwargs", [kw for part in bench_ladder.PARTS.values() for kw in part])
def test_the_ladder_reads_the_command_and_slope_the_env_sets(kwargs: dict[str, Any]) -> None:
    env = gym.make("QuadTrot-v0", **kwargs)
    core = env.unwrapped
    record = {"command_speed_mps": float(core.gait.speed), "command_yaw_rate_radps": float(core.config.yaw_rate)}
    assert np.array_equal(bench_ladder.command_of(kwargs, record), core.setup.command)
    assert kwargs.get("slope_deg", 0.0) == core.config.slope_deg
    env.close()


def test_a_ladder_variant_changes_the_foot_placement_policy_only_and_needs_a_name() -> None:
    todo = bench_ladder.episodes(["commands"], ["pi", "foot_placement"], [1], {"placement_window": 0.0})
    configs = {e.key.split("|")[2]: dict(e.policy.config) for e in todo}
    assert configs == {"pi": {}, "foot_placement": {"placement_window": 0.0}}
    with pytest.raises(ValueError, match="placement_window"):
        bench_ladder.episodes(["commands"], ["foot_placement"], [1], {"placement_window": -1.0})
    with pytest.raises(SystemExit):
        bench_ladder.main(["--foot-placement", '{"placement_window": 0.0}'])
