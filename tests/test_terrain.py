"""The slope estimate from the stance feet (``controllers.terrain``) and FootPlacementPI on ±10°
slopes (issue 12's slope floor). Short episodes; the full table is ``benchmarks/bench_ladder.py``."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import quadtrot_env  # noqa: F401  (registers QuadTrot-v0)
from controllers import FootPlacementConfig, FootPlacementPI, terrain

NOMINAL = np.array([[0.36, 0.30, -0.47], [0.36, -0.30, -0.47], [-0.36, 0.30, -0.47], [-0.36, -0.30, -0.47]])
DIAGONALS = (np.array([True, False, False, True]), np.array([False, True, True, False]))


def _feet_on_plane(gradient: tuple[float, float], roll: float, pitch: float) -> np.ndarray:
    """Feet ``(1, 4, 3)`` in {B} of a body tilted by ``roll, pitch`` (z-y-x Euler: {B} to the level
    frame is ``Ry(pitch)·Rx(roll)``) whose feet lie on the plane ``z = gx·x + gy·y - 0.47`` of the
    level frame."""
    level = NOMINAL.copy()
    level[:, 2] = gradient[0] * level[:, 0] + gradient[1] * level[:, 1] - 0.47
    c, s = math.cos(roll), math.sin(roll)
    rx = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    c, s = math.cos(pitch), math.sin(pitch)
    ry = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return (level @ (ry @ rx))[None]  # (Ry·Rx)^T·p per foot, as rows


@pytest.mark.parametrize(("gradient", "roll", "pitch"), [((0.0, 0.0), 0.0, 0.0), ((0.18, -0.05), 0.04, -0.1)])
def test_four_feet_give_the_plane_they_stand_on(gradient, roll, pitch):
    feet = _feet_on_plane(gradient, roll, pitch)
    fit = terrain.update_fit(
        np.zeros((1, terrain.STATE_SIZE)), feet, np.array([[roll, pitch]]), np.ones((1, 4), bool), 1.0
    )
    np.testing.assert_allclose(terrain.gradient(fit)[0], gradient, atol=2e-3)  # the prior's pull: < 1 %


def test_alternating_diagonals_give_both_directions():
    """A trot's pairs each see one diagonal; together they pin down both components."""
    gradient, roll, pitch = (-0.176, 0.07), 0.02, 0.05
    feet, tilt = _feet_on_plane(gradient, roll, pitch), np.array([[roll, pitch]])
    fit = np.zeros((1, terrain.STATE_SIZE))
    for k in range(400):
        fit = terrain.update_fit(fit, feet, tilt, DIAGONALS[(k // 50) % 2][None], 0.02)
    np.testing.assert_allclose(terrain.gradient(fit)[0], gradient, atol=5e-3)


def test_one_diagonal_alone_cannot_tell_the_other_direction():
    """One pair's line spans one direction; the prior reads the unseen one as flat, not as noise."""
    fit = terrain.update_fit(
        np.zeros((1, terrain.STATE_SIZE)), _feet_on_plane((0.1, 0.0), 0, 0), np.zeros((1, 2)), DIAGONALS[0][None], 1.0
    )
    along = NOMINAL[0, :2] - NOMINAL[3, :2]
    along /= np.linalg.norm(along)
    s = terrain.gradient(fit)[0]
    assert s @ along == pytest.approx(0.1 * along[0], rel=0.01)  # the slope along LF-RH, seen
    assert abs(s @ np.array([-along[1], along[0]])) < 0.01  # across it: flat


@pytest.mark.parametrize("contacts", [[False] * 4, [True, False, False, False]])
def test_fewer_than_two_feet_down_keep_the_fit(contacts):
    fit = np.array([[0.1, 0.01, 0.09, 0.02, -0.003]])
    out = terrain.update_fit(fit, _feet_on_plane((0.3, 0.3), 0, 0), np.zeros((1, 2)), np.array([contacts]), 0.5)
    np.testing.assert_array_equal(out, fit)


def test_shrink_takes_the_deadband_off_the_size_and_keeps_the_direction():
    out = terrain.shrink(np.array([[0.03, 0.04], [0.01, 0.0], [0.0, 0.0]]), 0.02)
    np.testing.assert_allclose(out, [[0.018, 0.024], [0.0, 0.0], [0.0, 0.0]], atol=1e-15)


def test_on_flat_ground_the_terrain_shear_changes_nothing():
    """The estimate's wander on flat ground stays inside the deadband: the same actions as without it."""
    actions = []
    for on in (True, False):
        env = gym.make("QuadTrot-v0", episode_duration=4.0)
        policy = FootPlacementPI(env, FootPlacementConfig(terrain=on))
        obs, _ = env.reset(seed=43)
        run, done = [], False
        while not done:
            action, _ = policy.predict(obs)
            run.append(action)
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        actions.append(np.array(run))
    np.testing.assert_array_equal(actions[0], actions[1])


def _slope_run(slope_deg: float, config: FootPlacementConfig | None = None) -> tuple[float, bool, np.ndarray]:
    """Progress along the slope over the command after t = 3 s, whether it fell, and the final estimate."""
    env = gym.make("QuadTrot-v0", slope_deg=slope_deg, forward_speed=0.3, episode_duration=6.0)
    policy = FootPlacementPI(env, config)
    obs, _ = env.reset(seed=41)
    state, start, v = None, True, []
    while True:
        action, state = policy.predict(obs, state, np.array([start]))
        start = False
        obs, _, terminated, truncated, info = env.step(action)
        if info["time"] >= 3.0:
            v.append(info["forward_velocity"])
        if terminated or truncated:
            break
    progress = float(np.mean(v)) / math.cos(math.radians(slope_deg)) / 0.3 if v else 0.0
    return progress, bool(terminated), terrain.gradient(policy.layout.get(state, "terrain"))[0]


@pytest.mark.parametrize("slope_deg", [10.0, -10.0])
def test_foot_placement_walks_up_and_down_a_ten_degree_slope(slope_deg):
    progress, fell, gradient = _slope_run(slope_deg)
    assert not fell
    assert progress >= 0.8  # issue 12's floor: 80 % of the commanded progress along the slope
    assert math.degrees(math.atan(gradient[0])) == pytest.approx(slope_deg, abs=1.0)
    assert abs(gradient[1]) < 0.02


def test_without_the_terrain_estimate_the_climb_fails():
    """The leg-vector method alone saturates the foot offsets on 10°: the robot slides back or falls."""
    progress, fell, _ = _slope_run(10.0, FootPlacementConfig(terrain=False))
    assert fell or progress < 0.5


def test_terrain_config_rejects_bad_values():
    with pytest.raises(
        ValueError, match=r"FootPlacementConfig.terrain_filter must be a finite number in \(0, 100\] s; got 0.0"
    ):
        FootPlacementConfig(terrain_filter=0.0)
    with pytest.raises(ValueError, match=r"FootPlacementConfig.terrain must be True or False; got 1"):
        FootPlacementConfig(terrain=1)
    with pytest.raises(
        ValueError, match=r"FootPlacementConfig.terrain_deadband must be a finite number in \[0, 1\]; got nan"
    ):
        FootPlacementConfig(terrain_deadband=float("nan"))
