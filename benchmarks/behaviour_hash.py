"""A fingerprint of what the classical policies do: SHA-256 of their actions over the ladder's cases.

Usage: python -m benchmarks.behaviour_hash [--seeds 2] [--first-seed 4000] [--out FILE]

Runs ``OpenLoopTrot``, ``PIAttitudeController`` and ``FootPlacementPI`` on every case of
``bench_ladder.py`` (the six commands, the 600 N pushes, the ±10° slopes), on the joystick with
pushes and domain randomisation, and on one batch of four robots of the vector env, and hashes
every action they emit (float64 bytes, in order). A refactor that claims "behaviour unchanged"
must leave every hash as it was; the JSON lists one hash per policy and case, so a change points
at where it is. Prints the JSON; writes it to ``--out`` when given.
"""

from __future__ import annotations

import argparse
import hashlib
import json
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import quadtrot_env  # noqa: F401  (registers the envs)
from benchmarks.bench_ladder import PARTS, case_name
from controllers import FootPlacementPI, OpenLoopTrot, PIAttitudeController

POLICIES = {"open_loop": OpenLoopTrot, "pi": PIAttitudeController, "foot_placement": FootPlacementPI}
JOYSTICK = {
    "push_force": 400.0,
    "push_duration": 0.1,
    "push_interval": 3.0,
    "domain_randomization": True,
    "episode_duration": 8.0,
}
"""The hard joystick case (pushes + domain randomisation)."""
VECTOR_ROBOTS, VECTOR_STEPS = 4, 600


def episode_actions(env: gym.Env, policy: Any, seed: int) -> Iterator[np.ndarray]:
    """Every action ``policy`` (SB3's ``predict``) emits over one episode from ``env.reset(seed=seed)``
    (a runner record keeps no actions, so the hash steps the episode itself)."""
    obs, _ = env.reset(seed=seed)
    state, start = None, np.array([True])
    while True:
        action, state = policy.predict(obs, state, start)
        start = np.array([False])
        obs, _, terminated, truncated, _ = env.step(action)
        yield action
        if terminated or truncated:
            return


def episode_hash(env_id: str, kwargs: dict[str, Any], policy: str, seed: int) -> str:
    """SHA-256 of every action ``policy`` emits over one episode."""
    env = gym.make(env_id, **kwargs)
    digest = hashlib.sha256()
    for action in episode_actions(env, POLICIES[policy](env), seed):
        digest.update(np.ascontiguousarray(action, dtype=np.float64).tobytes())
    env.close()
    return digest.hexdigest()


def vector_hash(policy: str, seed: int) -> str:
    """SHA-256 of ``policy``'s actions on a batch of robots with autoreset (episode starts passed)."""
    env = gym.make_vec("QuadTrot-v0", num_envs=VECTOR_ROBOTS, vectorization_mode="vector_entry_point")
    ctrl = POLICIES[policy](env)
    digest = hashlib.sha256()
    obs, _ = env.reset(seed=seed)
    state, start = None, np.ones(VECTOR_ROBOTS, dtype=bool)
    for _ in range(VECTOR_STEPS):
        action, state = ctrl.predict(obs, state, start)
        digest.update(np.ascontiguousarray(action, dtype=np.float64).tobytes())
        obs, _, terminated, truncated, _ = env.step(action)
        start = terminated | truncated
    env.close()
    return digest.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--first-seed", type=int, default=4000)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    cases = [(case_name(kw), "QuadTrot-v0", kw) for part in PARTS.values() for kw in part]
    cases.append(("joystick pushes + DR", "QuadTrotJoystick-v0", JOYSTICK))
    jobs = [(name, env_id, kw, p, s) for name, env_id, kw in cases for p in POLICIES for s in seeds]
    hashes: dict[str, dict[str, str]] = {}
    for name, env_id, kw, p, s in tqdm(jobs, desc="behaviour hash"):
        hashes.setdefault(p, {})[f"{name} seed {s}"] = episode_hash(env_id, kw, p, s)
    for p in POLICIES:
        hashes[p][f"vector x{VECTOR_ROBOTS} seed {seeds[0]}"] = vector_hash(p, seeds[0])
    overall = hashlib.sha256(json.dumps(hashes, sort_keys=True).encode()).hexdigest()
    result = {"seeds": seeds, "overall": overall, "hashes": hashes}
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        with open(args.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
