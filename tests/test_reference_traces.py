"""The env replays traces recorded before the step pipeline was rebuilt (issue 13), to rounding.

``tests/data/reference_traces.npz`` was made on the previous implementation (the PI-driven traces,
``pi_base`` and the PI episode, again after the PI's ki went from 60 to 40): for each config,
``env.reset(seed=5)``, then 300 steps of ``np.random.default_rng(0).uniform(-1, 1, 12)`` actions,
resetting (no seed) on terminated/truncated and appending the reset observation; plus a full 9 s
PI episode from seed 0. The trot is chaotic, so any change in the arithmetic shows here. The PI
traces (``pi_base_*``, ``pi_episode_obs``) were re-recorded after the straightness change (the PI's
compliance feed-forward and yaw hold, issue 12) and again after its sway gain went from 1 to 0.93
(``pi_base_*`` once more after the PI's anti-windup, which the random actions' tilts set off; the
undisturbed PI episode did not change); the other keys are unchanged.

Bit for bit only on a CPU like the one they were recorded on: on another (an AMD EPYC, against the
recording machine's) the arithmetic rounds differently in the last bits from the first step
(1e-13 over the first 50 steps), and the chaotic trot grows that to about 1e-6 by step 300. So the
traces must match to :data:`ROUNDING` over the first :data:`EARLY` steps, where any change of a
formula or a constant shows orders of magnitude above it, and to :data:`CHAOS` over the whole
trace. That the same seed gives the same result bit for bit on one machine is checked by
``tests/test_env.py`` and ``tests/test_scenarios.py``.
"""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from controllers import PIAttitudeController

TRACES = Path(__file__).parent / "data" / "reference_traces.npz"
RECORDED_ON = "4.0.1"
"""The MuJoCo release the traces were recorded on (pinned in ``pyproject.toml``): another release
may round differently in the last bits, and the chaotic trot amplifies that."""
EARLY = 50
"""Steps over which a replay must agree with its trace to :data:`ROUNDING`."""
ROUNDING = 1e-9
"""Largest difference from a trace over its first :data:`EARLY` steps (last-bit rounding: 1e-13 seen)."""
CHAOS = 1e-4
"""Largest difference from a trace over all of it (rounding grown by the chaotic trot: 1.6e-6 seen)."""
CONFIGS = {
    "flat": {},
    "push": {"scenario": "push"},
    "payload": {"scenario": "payload"},
    "dr": {"domain_randomization": True},
    "pi_base": {"base_policy": "pi"},
}


@pytest.fixture(scope="module")
def traces() -> dict[str, np.ndarray]:
    assert mujoco.__version__ == RECORDED_ON, (
        f"the reference traces were recorded on MuJoCo {RECORDED_ON}, this is {mujoco.__version__}: "
        "install the pinned release (pip install .) or re-record the traces and the benchmarks"
    )
    with np.load(TRACES) as f:
        return {k: f[k] for k in f.files}


def assert_replays(actual: np.ndarray, recorded: np.ndarray) -> None:
    """``actual`` is ``recorded`` up to rounding: :data:`ROUNDING` over the first :data:`EARLY` rows,
    :data:`CHAOS` over all of them."""
    assert actual.shape == recorded.shape, f"{actual.shape} steps against the trace's {recorded.shape}"
    np.testing.assert_allclose(actual[:EARLY], recorded[:EARLY], rtol=0, atol=ROUNDING)
    np.testing.assert_allclose(actual, recorded, rtol=0, atol=CHAOS)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_random_actions_replay_the_reference(traces, name):
    env = gym.make("QuadTrot-v0", **CONFIGS[name])
    obs, _ = env.reset(seed=5)
    rng = np.random.default_rng(0)
    observations, rewards = [obs], []
    for _ in range(300):
        obs, reward, terminated, truncated, _ = env.step(rng.uniform(-1, 1, 12))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            obs, _ = env.reset()
            observations.append(obs)
    assert_replays(np.array(observations), traces[f"{name}_obs"])
    assert_replays(np.array(rewards), traces[f"{name}_rew"])


def test_pi_episode_replays_the_reference(traces):
    env = gym.make("QuadTrot-v0")
    pi = PIAttitudeController(env)
    obs, _ = env.reset(seed=0)
    observations, state, k = [obs], None, 0
    while True:
        action, state = pi.predict(obs, state, np.array([k == 0]))
        obs, _, terminated, truncated, _ = env.step(action)
        observations.append(obs)
        k += 1
        if terminated or truncated:
            break
    assert_replays(np.array(observations), traces["pi_episode_obs"])
