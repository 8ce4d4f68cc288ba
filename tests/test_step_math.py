"""The compiled per-step math: each kernel against its plain-Python source and against independent
numpy/MuJoCo computations of the same quantities."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import gymnasium as gym
import mujoco
import numpy as np
import pytest

from quadtrot_env import constants as C
from quadtrot_env import rewards, step_math
from quadtrot_env.config import RewardScales
from quadtrot_env.kinematics import _ik_closed_form
from quadtrot_env.observation import OBS_SIZE, OBS_SLICES, observed_clock
from quadtrot_env.rotations import quat_to_rpy
from quadtrot_env.tables import FOOT, MOTION, PARAMS, REWARD_TERMS


def _unit_quat(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _obs_inputs(rng: np.random.Generator, index: np.ndarray, params: np.ndarray) -> tuple:
    imu = np.r_[_unit_quat(rng), rng.normal(size=3) * 50]
    return (
        imu,
        rng.normal(size=19) * 2,
        rng.normal(size=18) * 80,
        index,
        float(rng.uniform(0, 5)),
        float(rng.uniform(-4, 4)),
        rng.integers(0, 2, 4).astype(float),
        rng.uniform(-1, 1, 12),
        rng.normal(size=3),
        params,
        np.full(OBS_SIZE, -3.0),
        np.full(OBS_SIZE, 3.0),
    )


def test_compiled_kernels_match_their_python_source():
    """Same inputs, same outputs to rounding (LLVM's libm may differ from CPython's in the last bit)."""
    rng = np.random.default_rng(3)
    env = gym.make("QuadTrot-v0", yaw_rate=0.2).unwrapped
    index, params = env.world.ids.index, env.setup.params
    for _ in range(50):
        inputs = _obs_inputs(rng, index, params)
        fast, slow = np.empty(OBS_SIZE), np.empty(OBS_SIZE)
        step_math._observation(*inputs, fast)
        step_math._observation.py_func(*inputs, slow)
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)

        qpos, qvel, ref = np.r_[rng.normal(size=3), _unit_quat(rng)], rng.normal(size=6), float(rng.normal())
        fast, slow = np.empty(MOTION.size), np.empty(MOTION.size)
        step_math._motion(qpos, qvel, ref, 0.5, 0.18, fast)
        step_math._motion.py_func(qpos, qvel, ref, 0.5, 0.18, slow)
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)

        args = (
            fast,
            rng.normal(size=3) * 0.3,
            rng.uniform(-1, 1, 12),
            rng.uniform(-1, 1, 12),
            rng.normal(size=12) * 40,
            (rng.uniform(size=4) > 0.5).astype(float),
            (rng.uniform(size=4) > 0.5).astype(float),
            np.c_[rng.uniform(-0.01, 0.06, 4), rng.uniform(0, 1, 4), [1.0, 0.0, 0.0, 1.0], [0.3, 0.0, 0.0, 0.05]],
            rng.normal(size=2) * 0.3,
            bool(rng.uniform() > 0.5),
            params,
        )
        scales = rewards.scale_vector(RewardScales(**{name: 1.0 for name in rewards.TERM_NAMES}))
        n_terms = len(rewards.TERM_NAMES)
        out_fast, out_slow = np.empty(n_terms), np.empty(n_terms)
        total = rewards.scaled_terms(*args, scales, out_fast)
        assert total == pytest.approx(rewards.scaled_terms.py_func(*args, scales, out_slow), rel=1e-12)
        np.testing.assert_allclose(out_fast, out_slow, rtol=1e-12, atol=0)


def test_ik_kernel_matches_python_source(our_kin):
    rng = np.random.default_rng(4)
    for _ in range(100):
        p = our_kin.hip_positions + np.array([0.0, 0.0, -0.45]) + rng.uniform(-0.3, 0.3, (4, 3))
        fast, slow = np.empty((4, 3)), np.empty((4, 3))
        assert _ik_closed_form(p, our_kin._ik_table, fast) == _ik_closed_form.py_func(p, our_kin._ik_table, slow)
        np.testing.assert_allclose(fast, slow, rtol=0, atol=1e-12)


def test_clip_action_clips_and_names_the_first_non_finite_entry():
    out = np.empty(12)
    assert step_math.clip_action(np.linspace(-3, 3, 12), out) == -1
    np.testing.assert_array_equal(out, np.clip(np.linspace(-3, 3, 12), -1, 1))
    for bad in (np.nan, np.inf, -np.inf):
        a = np.zeros(12)
        a[[4, 9]] = bad
        assert step_math.clip_action(a, out) == 4
    assert step_math.clip_action(np.full(12, 1e308), out) == -1 and np.all(out == 1.0)


def test_all_finite_spots_any_bad_entry():
    qpos, qvel = np.zeros(19), np.full(18, 1e308)
    assert step_math.all_finite(qpos, qvel)
    for arr, i in ((qpos, 0), (qpos, 18), (qvel, 5)):
        arr[i] = np.nan
        assert not step_math.all_finite(qpos, qvel)
        arr[i] = 0.0


def test_reward_terms_come_out_in_named_order():
    """Entry k of ``scaled_terms`` is scale_k times the term function named ``TERM_NAMES[k]``."""
    rng = np.random.default_rng(5)
    motion = np.empty(MOTION.size)
    for name in MOTION:
        motion[MOTION[name]] = rng.normal() * 0.2
    m = {name: float(motion[MOTION[name]][0]) for name in MOTION}
    a, a_prev, tau = rng.uniform(-1, 1, 12), rng.uniform(-1, 1, 12), rng.normal(size=12) * 30
    contact, swing = np.array([1.0, 0.0, 1.0, 1.0]), np.array([0.0, 1.0, 1.0, 0.0])
    command = np.array([0.1, 0.05, -0.3])
    clearance, speed = rng.uniform(-0.01, 0.06, 4), rng.uniform(0, 1, 4)
    first, air = np.array([1.0, 0.0, 0.0, 1.0]), np.array([0.3, 0.0, 0.0, 0.05])
    distance = np.array([0.2, -0.1])
    feet = np.zeros((4, FOOT.size))
    for name, column in (("clearance", clearance), ("speed", speed), ("first_contact", first), ("air_time", air)):
        feet[:, FOOT.index(name)] = column
    expected = {
        "alive": rewards.alive(),
        "attitude": rewards.attitude(m["roll"], m["pitch"]),
        "forward_velocity": rewards.forward_velocity(m["forward_velocity"], 0.1),
        "lateral_drift": rewards.lateral_drift(m["lateral_velocity"], 0.05),
        "heading": rewards.heading(m["heading_error"]),
        "height": rewards.height(m["height_error"]),
        "action": rewards.action(a),
        "action_rate": rewards.action_rate(a, a_prev),
        "torque": rewards.torque(tau),
        "linear_tracking": rewards.linear_tracking(m["forward_velocity"], m["lateral_velocity"], 0.1, 0.05),
        "yaw_tracking": rewards.yaw_tracking(m["yaw_rate"], -0.3),
        "gait": rewards.gait(contact, swing),
        "vertical_velocity": rewards.vertical_velocity(m["vertical_velocity"]),
        "roll_pitch_rate": rewards.roll_pitch_rate(m["roll_rate"], m["pitch_rate"]),
        "feet_air_time": rewards.feet_air_time(air, first, 0.1, command),
        "feet_clearance": rewards.feet_clearance(clearance, speed, 0.04),
        "feet_slip": rewards.feet_slip(contact, speed),
        "termination": rewards.termination(True),
        "distance_tracking": rewards.distance_tracking(distance),
    }
    assert set(expected) == set(rewards.TERM_NAMES) == set(REWARD_TERMS)
    scales = np.arange(1.0, 1.0 + len(rewards.TERM_NAMES))
    out = np.empty(len(rewards.TERM_NAMES))
    params = np.zeros(PARAMS.size)
    params[PARAMS["air_time_target"]], params[PARAMS["clearance_height"]] = 0.1, 0.04
    total = rewards.scaled_terms(
        motion, command, a, a_prev, tau, contact, swing, feet, distance, True, params, scales, out
    )
    for k, name in enumerate(rewards.TERM_NAMES):
        assert out[REWARD_TERMS.index(name)] == out[k] == pytest.approx(scales[k] * expected[name], rel=1e-12), name
    assert total == pytest.approx(out.sum(), rel=1e-12)
    assert expected["torque"] == pytest.approx(-float(tau @ tau)) and expected["attitude"] < 0


def _python_contacts(env) -> tuple[np.ndarray, bool, np.ndarray]:
    """Reference: walk MuJoCo's contact list by name; normal forces from ``mj_contactForce``."""
    m, d = env.model, env.data
    feet, touching, force = np.zeros(4), False, np.zeros(4)
    for i in range(d.ncon):
        bodies = [int(m.geom_bodyid[g]) for g in d.contact.geom[i]]
        if (bodies[0] == 0) == (bodies[1] == 0):
            continue
        robot_geom = int(d.contact.geom[i][1] if bodies[0] == 0 else d.contact.geom[i][0])
        name = m.geom(robot_geom).name
        if name in C.FOOT_GEOM_NAMES:
            feet[C.FOOT_GEOM_NAMES.index(name)] = 1.0
            wrench = np.zeros(6)
            mujoco.mj_contactForce(m, d, i, wrench)
            force[C.FOOT_GEOM_NAMES.index(name)] += wrench[0]
        touching |= m.body(int(m.geom_bodyid[robot_geom])).name in (C.BASE_BODY_NAME, *C.THIGH_BODY_NAMES)
    return feet, touching, force


def test_observation_slices_and_info_match_independent_readings():
    """Every observation slice and the info's base state, recomputed from MjData with numpy/MuJoCo."""
    env = gym.make("QuadTrot-v0", yaw_rate=0.3).unwrapped
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    for k in range(250):
        a = rng.uniform(-0.4, 0.4, 12)
        obs, _, _, _, info = env.step(a)
        if k % 10:
            continue
        d = env.data
        quat = d.sensor(C.IMU_QUAT_SENSOR).data
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, quat)
        np.testing.assert_allclose(obs[OBS_SLICES["gravity"]], R.reshape(3, 3).T @ [0, 0, -1], atol=1e-12)
        ref = env.heading_reference()
        yaw_err = (quat_to_rpy(quat)[2] - ref + math.pi) % (2 * math.pi) - math.pi
        assert obs[OBS_SLICES["heading_error"]][0] == pytest.approx(yaw_err, abs=1e-12)
        np.testing.assert_array_equal(obs[OBS_SLICES["gyro"]], d.sensor(C.IMU_GYRO_SENSOR).data)
        np.testing.assert_array_equal(obs[OBS_SLICES["joint_pos"]], [d.joint(n).qpos[0] for n in C.JOINT_NAMES])
        np.testing.assert_array_equal(obs[OBS_SLICES["joint_vel"]], [d.joint(n).qvel[0] for n in C.JOINT_NAMES])
        phase = 2 * math.pi * env.gait.phase(max(d.time - env.config.stand_duration, 0.0))
        np.testing.assert_allclose(obs[OBS_SLICES["phase"]], [math.sin(phase), math.cos(phase)], atol=1e-12)
        assert obs[OBS_SLICES["stand_progress"]][0] == min(d.time / env.config.stand_duration, 1.0)
        clock_phase, clock_progress = observed_clock(d.time, env.config.stand_duration, env.gait.period)
        np.testing.assert_allclose(obs[OBS_SLICES["phase"]], clock_phase, atol=1e-12)
        assert obs[OBS_SLICES["stand_progress"]][0] == clock_progress
        feet, touching, force = _python_contacts(env)
        np.testing.assert_array_equal(obs[OBS_SLICES["foot_contact"]], feet)
        np.testing.assert_array_equal(info["foot_contact"], feet > 0)
        np.testing.assert_allclose(info["foot_force"], force, rtol=1e-9, atol=1e-9)
        np.testing.assert_array_equal(info["foot_pos"], [d.geom(n).xpos for n in C.FOOT_GEOM_NAMES])
        np.testing.assert_array_equal(info["planned_swing"], env.planner.plan(d.time).swing)
        assert env.pipeline.flag("body_on_floor")[0] == touching
        np.testing.assert_array_equal(obs[OBS_SLICES["last_action"]], a)
        np.testing.assert_array_equal(obs[OBS_SLICES["command"]], env.command)

        rpy = quat_to_rpy(d.qpos[3:7])
        assert info["roll_deg"] == pytest.approx(math.degrees(rpy[0]), abs=1e-10)
        assert info["pitch_deg"] == pytest.approx(math.degrees(rpy[1]), abs=1e-10)
        c, s = math.cos(ref), math.sin(ref)
        assert info["forward_velocity"] == pytest.approx(c * d.qvel[0] + s * d.qvel[1], abs=1e-12)
        assert info["lateral_velocity"] == pytest.approx(-s * d.qvel[0] + c * d.qvel[1], abs=1e-12)


def test_info_after_physics_error_is_finite_and_zero_reward():
    env = gym.make("QuadTrot-v0")
    env.reset(seed=0)
    env.unwrapped.data.qvel[:] = np.nan
    _, reward, terminated, _, info = env.step(np.zeros(12))
    assert terminated and info["physics_error"] and reward == 0.0
    scalars = [v for k, v in info.items() if isinstance(v, float)]
    assert all(math.isfinite(v) for v in scalars)
    assert all(info[k] == 0.0 for k in rewards.INFO_KEYS)


_ROLLOUT = """
import gymnasium as gym, numpy as np, sys, quadtrot_env
env = gym.make("QuadTrot-v0", scenario="push")
obs, _ = env.reset(seed=1)
rng = np.random.default_rng(1)
rows = [obs]
for _ in range(120):
    obs, reward, *_ = env.step(rng.uniform(-0.5, 0.5, 12))
    rows.append(np.r_[obs, reward])
np.save(sys.argv[1], np.concatenate(rows))
"""


@pytest.mark.slow
def test_uncompiled_env_walks_the_same_episode(tmp_path):
    """``NUMBA_DISABLE_JIT=1`` (the debugging mode) runs the same episode as the compiled env."""
    runs = {}
    for jit in ("0", "1"):
        out = tmp_path / f"disable_jit_{jit}.npy"
        env = {**os.environ, "NUMBA_DISABLE_JIT": jit}
        subprocess.run([sys.executable, "-c", _ROLLOUT, str(out)], check=True, env=env, timeout=300)
        runs[jit] = np.load(out)
    np.testing.assert_allclose(runs["1"], runs["0"], rtol=0, atol=1e-9)


_KERNEL = """
from numba import njit
from quadtrot_env import jit
from pkg import table
from pkg.table import LAYOUT

_OFFSET = LAYOUT.start("b")
DEPENDS = (table,)
_KEY = jit.dependency_key(*DEPENDS)


@njit(cache=True)
def read_b(x):
    return x[_OFFSET]


@njit(cache=True)
def _compiled_key():
    return _KEY


STALE = jit.guard(globals(), _compiled_key, _KEY)
"""


@pytest.mark.slow
def test_cached_kernels_follow_a_layout_declared_in_another_module(tmp_path):
    """numba caches a kernel with the layout offsets it read from another module frozen in, and
    does not notice when that module changes; jit.guard recompiles it (reordering a field must
    not silently change what a kernel reads)."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "kernel.py").write_text(_KERNEL)
    table = pkg / "table.py"
    run = "import numpy as np, pkg.kernel as k; print(k.read_b(np.arange(10.0)), k.STALE)"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), *sys.path])}
    env.pop("NUMBA_DISABLE_JIT", None)

    def read(fields: str) -> str:
        table.write_text(f"from quadtrot_env.layout import Layout\nLAYOUT = Layout({fields})\n")
        return subprocess.run(
            [sys.executable, "-c", run], env=env, check=True, capture_output=True, text=True
        ).stdout.split()

    assert read('{"a": 2, "b": 1}') == ["2.0", "False"]  # compiled and cached
    assert read('{"a": 2, "b": 1}') == ["2.0", "False"]  # from the cache
    assert read('{"b": 1, "a": 2}') == ["0.0", "True"]  # reordered: the stale cache is recompiled
    assert read('{"b": 1, "a": 2}') == ["0.0", "False"]  # and re-cached


def test_layout_names_every_field_once():
    from quadtrot_env.layout import Layout
    from quadtrot_env.observation import OBSERVATION
    from quadtrot_env.tables import MOTION, OUTCOME

    layout = Layout({"roll": 1, "gyro": 3, "yaw": 1})
    assert layout.size == 5 and layout["gyro"] == slice(1, 4) and layout.start("gyro") == 1 and layout.index("yaw") == 4
    with pytest.raises(ValueError, match="3 entries"):
        layout.index("gyro")
    with pytest.raises(ValueError, match="positive"):
        Layout({"x": 0})
    assert OBSERVATION.size == OBS_SIZE and list(OBSERVATION) == list(OBS_SLICES)
    assert MOTION.names[:2] == ("roll", "pitch") and "terminated" in OUTCOME


def test_planned_swing_reads_the_plan_table_at_each_counter():
    from quadtrot_env.tables import COUNTERS

    table = np.array([[True, False, False, True], [False, True, True, False], [True, True, False, False]])
    counters = np.zeros((2, COUNTERS.size), dtype=np.int64)
    counters[:, COUNTERS.index("step")] = [2, 0]
    swing, swing_f = np.zeros((2, 4), dtype=bool), np.zeros((2, 4))
    assert step_math.planned_swing(table, counters, swing, swing_f)
    np.testing.assert_array_equal(swing, table[[2, 0]])
    np.testing.assert_array_equal(swing_f, table[[2, 0]].astype(np.float64))
    counters[1, COUNTERS.index("step")] = 3  # past the table: nothing written
    before = swing.copy()
    assert not step_math.planned_swing(table, counters, swing, swing_f)
    np.testing.assert_array_equal(swing, before)
