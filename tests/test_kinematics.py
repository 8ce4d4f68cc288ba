"""Kinematics: the paper's MDH leg (SPEC §2-3) and the exact robot legs read from MuJoCo models."""

from __future__ import annotations

import numpy as np
import pytest

from quadtrot_env import constants as C
from quadtrot_env.gait import TrotGait
from quadtrot_env.kinematics import (
    IK_TOLERANCE,
    PAPER_LEG,
    RobotKinematics,
    geometric_ik,
    mdh_fk,
    mdh_table,
    mdh_transform,
)

L1, L2, L3 = PAPER_LEG.L1, PAPER_LEG.L2, PAPER_LEG.L3


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(a), np.cos(a))


# --------------------------------------------------------------------------------------------
# The paper's leg
# --------------------------------------------------------------------------------------------


def _closed_form(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """SPEC §2's printed foot position and rotation of 0T4."""
    t1, t2, t3 = q[..., 0], q[..., 1], q[..., 2]
    c1, s1, c2, s2 = np.cos(t1), np.sin(t1), np.cos(t2), np.sin(t2)
    c23, s23 = np.cos(t2 + t3), np.sin(t2 + t3)
    reach = L1 + L2 * c2 + L3 * c23
    p = np.stack([c1 * reach, s1 * reach, -(L2 * s2 + L3 * s23)], axis=-1)
    R = np.stack(
        [
            np.stack([c23 * c1, -s23 * c1, -s1], axis=-1),
            np.stack([c23 * s1, -s23 * s1, c1], axis=-1),
            np.stack([-s23, -c23, np.zeros_like(t1)], axis=-1),
        ],
        axis=-2,
    )
    return p, R


def test_paper_leg_lengths() -> None:
    np.testing.assert_allclose((L1, L2, L3), (0.07559, 0.27270, 0.33700), rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        mdh_table(),
        [[0, 0, 0, 0], [L1, -np.pi / 2, 0, 0], [L2, 0, 0, 0], [L3, 0, 0, 0]],
        atol=1e-15,
    )


def test_mdh_transform_matches_spec_matrix() -> None:
    rng = np.random.default_rng(10)
    n = 50
    a, alpha, d, theta = (
        rng.uniform(-1, 1, n),
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-1, 1, n),
        rng.uniform(-np.pi, np.pi, n),
    )
    T = mdh_transform(a, alpha, d, theta)
    assert T.shape == (n, 4, 4)
    for k in range(n):
        ct, st, ca, sa = np.cos(theta[k]), np.sin(theta[k]), np.cos(alpha[k]), np.sin(alpha[k])
        expected = np.array(
            [
                [ct, -st, 0.0, a[k]],
                [st * ca, ct * ca, -sa, -d[k] * sa],
                [st * sa, ct * sa, ca, d[k] * ca],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        np.testing.assert_allclose(T[k], expected, atol=1e-15)
    # Broadcasting: scalar link parameters against a vector of angles.
    Tb = mdh_transform(0.3, -np.pi / 2, 0.1, theta)
    np.testing.assert_allclose(Tb, mdh_transform(np.full(n, 0.3), np.full(n, -np.pi / 2), np.full(n, 0.1), theta))


def test_mdh_fk_matches_closed_form() -> None:
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (200, 3))
    T = mdh_fk(q)
    p, R = _closed_form(q)
    assert T.shape == (200, 4, 4)
    np.testing.assert_allclose(T[:, :3, 3], p, atol=1e-14)
    np.testing.assert_allclose(T[:, :3, :3], R, atol=1e-14)
    np.testing.assert_allclose(T[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (200, 1)), atol=0)
    # Leading dimensions are kept.
    assert mdh_fk(q.reshape(10, 20, 3)).shape == (10, 20, 4, 4)


@pytest.mark.parametrize("degrees", [(90.0, 30.0, -60.0), (90.0, 60.0, 30.0)])
def test_mdh_fk_paper_verification_poses(degrees: tuple[float, float, float]) -> None:
    q = np.radians(degrees)
    p, R = _closed_form(q)
    T = mdh_fk(q)
    np.testing.assert_allclose(T[:3, 3], p, atol=1e-14)
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-14)
    # θ1 = 90°: the leg hangs along +y of {0}, with no x component.
    assert abs(T[0, 3]) < 1e-15
    t2, t3 = q[1], q[2]
    assert T[1, 3] == pytest.approx(L1 + L2 * np.cos(t2) + L3 * np.cos(t2 + t3), abs=1e-14)
    assert T[2, 3] == pytest.approx(-(L2 * np.sin(t2) + L3 * np.sin(t2 + t3)), abs=1e-14)


def test_mdh_fk_pose_numbers() -> None:
    # Hand-computed from the lengths: (90, 30, -60) and (90, 60, 30) degrees.
    s3 = np.sqrt(3.0) / 2
    np.testing.assert_allclose(
        mdh_fk(np.radians([90, 30, -60]))[:3, 3], [0.0, L1 + (L2 + L3) * s3, -(L2 - L3) / 2], atol=1e-14
    )
    np.testing.assert_allclose(mdh_fk(np.radians([90, 60, 30]))[:3, 3], [0.0, L1 + L2 / 2, -(L2 * s3 + L3)], atol=1e-14)


def _paper_samples(rng: np.random.Generator, n: int, branch: str) -> np.ndarray:
    """Joint samples on ``branch`` whose foot is outside the HAA axis (so θ1 is recoverable)."""
    out = []
    while sum(len(o) for o in out) < n:
        q = np.stack([rng.uniform(-2.5, 2.5, n), rng.uniform(-1.2, 1.2, n), rng.uniform(0.2, 2.6, n)], axis=-1)
        if branch == "elbow":
            q[:, 2] *= -1
        reach = L1 + L2 * np.cos(q[:, 1]) + L3 * np.cos(q[:, 1] + q[:, 2])
        out.append(q[reach > 0.02])
    return np.concatenate(out)[:n]


@pytest.mark.parametrize("branch", ["elbow", "knee"])
def test_geometric_ik_fk_round_trip(branch: str) -> None:
    rng = np.random.default_rng(12 if branch == "elbow" else 13)
    q = _paper_samples(rng, 300, branch)
    p = mdh_fk(q)[:, :3, 3]
    res = geometric_ik(p, branch=branch)
    assert res.q.shape == q.shape and res.success.shape == (300,) and res.residual.shape == (300,)
    assert np.all(res.success)
    assert res.residual.max() <= 1e-9
    np.testing.assert_allclose(mdh_fk(res.q)[:, :3, 3], p, atol=1e-9)
    np.testing.assert_allclose(_wrap(res.q - q), 0.0, atol=1e-9)
    if branch == "elbow":
        assert np.all(res.q[:, 2] < 0)
    else:
        assert np.all(res.q[:, 2] > 0)


def test_geometric_ik_branches_differ_and_both_reach() -> None:
    p = mdh_fk(np.radians([90.0, 30.0, -60.0]))[:3, 3]
    elbow, knee = geometric_ik(p, branch="elbow"), geometric_ik(p, branch="knee")
    np.testing.assert_allclose(elbow.q, np.radians([90.0, 30.0, -60.0]), atol=1e-12)
    assert knee.q[2] == pytest.approx(np.radians(60.0), abs=1e-12)
    np.testing.assert_allclose(mdh_fk(knee.q)[:3, 3], p, atol=1e-12)
    assert bool(elbow.success) and bool(knee.success)


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("target", [(2.0, 0.0, 0.0), (0.0, 0.0, -1.5), (L1 + 0.01, 0.0, 0.0), (L1, 0.0, 0.0)])
@pytest.mark.parametrize("branch", ["elbow", "knee"])
def test_geometric_ik_unreachable(target: tuple[float, float, float], branch: str) -> None:
    res = geometric_ik(np.array(target), branch=branch)
    assert not bool(res.success)
    assert np.all(np.isfinite(res.q))
    assert float(res.residual) > 0.0
    assert float(res.residual) == pytest.approx(np.linalg.norm(mdh_fk(res.q)[:3, 3] - np.array(target)), abs=1e-12)


@pytest.mark.parametrize("theta1, phi", [(0.7, 0.4), (-2.0, -0.3), (np.pi / 2, 0.0)])
def test_geometric_ik_far_target_residual_is_distance_beyond_reach(theta1: float, phi: float) -> None:
    # A target 2 m from the HFE joint, in the leg plane of θ1: the nearest reachable point is the
    # straight leg pointing at it, L2 + L3 from HFE.
    radial = np.array([np.cos(theta1), np.sin(theta1), 0.0])
    hfe = L1 * radial
    u = np.cos(phi) * radial + np.sin(phi) * np.array([0.0, 0.0, -1.0])
    p = hfe + 2.0 * u
    for branch in ("elbow", "knee"):
        res = geometric_ik(p, branch=branch)
        assert not bool(res.success)
        assert float(res.residual) == pytest.approx(2.0 - (L2 + L3), abs=1e-9)
        np.testing.assert_allclose(mdh_fk(res.q)[:3, 3], hfe + (L2 + L3) * u, atol=1e-9)
        assert abs(float(res.q[2])) < 1e-9  # clamped to the straight leg


def test_geometric_ik_invalid_inputs() -> None:
    with pytest.raises(ValueError):
        geometric_ik(np.array([0.1, np.nan, -0.4]))
    with pytest.raises(ValueError):
        geometric_ik(np.array([0.1, 0.2, np.inf]))
    with pytest.raises(ValueError, match="branch"):
        geometric_ik(np.array([0.1, 0.2, -0.4]), branch="elbows")  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        geometric_ik(np.zeros((5, 2)))
    with pytest.raises(ValueError):
        mdh_fk(np.array([0.0, np.nan, 0.0]))


@pytest.mark.parametrize("branch", ["elbow", "knee"])
def test_paper_ik_check_on_planned_foot_path(branch: str) -> None:
    """SPEC §3 / Figs. 9-11: plan a foot path, IK, FK, overlay on the plan."""
    gait = TrotGait(period=2.0, step_height=0.04, step_length=0.10)
    t = np.linspace(0.0, gait.period, 801)
    off = gait.offsets(t).position[:, C.LEG_NAMES.index("LF")]  # (n, 3): x forward, z up
    H = 0.52
    # Leg frame {0}: θ1 = 90° hangs the leg along +y0 (down), z0 points forward.
    plan = np.stack([np.zeros_like(t), H - off[:, 2], off[:, 0]], axis=-1)
    res = geometric_ik(plan, branch=branch)
    assert np.all(res.success)
    overlay = mdh_fk(res.q)[:, :3, 3]
    assert np.abs(overlay - plan).max() <= 1e-9
    np.testing.assert_allclose(res.q[:, 0], np.pi / 2, atol=1e-12)
    # The path really moves: swing lifts the foot by h, and x spans at least the step length.
    assert np.ptp(plan[:, 1]) == pytest.approx(0.04, abs=1e-9)
    assert np.ptp(plan[:, 2]) >= 0.10 - 1e-9


# --------------------------------------------------------------------------------------------
# The robot's legs (both models)
# --------------------------------------------------------------------------------------------


def _random_q(rng: np.random.Generator, n: int, kin: RobotKinematics) -> np.ndarray:
    """Joint samples on each leg's IK branch: KFE sign = knee_sign * axis_sign."""
    q = np.empty((n, C.N_LEGS, 3))
    q[..., 0] = rng.uniform(-0.3, 0.3, (n, C.N_LEGS))
    q[..., 1] = rng.uniform(-0.5, 0.5, (n, C.N_LEGS))
    q[..., 2] = rng.uniform(0.3, 1.5, (n, C.N_LEGS)) * kin.knee_sign * kin.axis_sign[:, 2]
    return q


def _reach(kin: RobotKinematics) -> np.ndarray:
    return np.linalg.norm(kin.kfe_offset[:, [0, 2]], axis=-1) + np.linalg.norm(kin.foot_offset[:, [0, 2]], axis=-1)


def test_geometry_matches_reference_readme(robot) -> None:
    _, kin = robot
    sx, sy = np.array([1, 1, -1, -1]), np.array([1, -1, 1, -1])
    np.testing.assert_allclose(kin.haa_pos, np.stack([0.2999 * sx, 0.104 * sy, 0 * sx], -1), atol=1e-5)
    np.testing.assert_allclose(kin.hfe_offset, np.stack([0.0599 * sx, 0.08381 * sy, 0 * sx], -1), atol=1e-5)
    np.testing.assert_allclose(kin.kfe_offset, np.stack([0 * sx, 0.1003 * sy, -0.285 + 0 * sx], -1), atol=1e-5)
    np.testing.assert_allclose(
        kin.foot_offset, np.stack([0.08795 * sx, 0.01305 * sy, -0.31547 + 0 * sx], -1), atol=1e-5
    )
    np.testing.assert_allclose(kin.foot_radius, 0.03)
    np.testing.assert_array_equal(kin.knee_sign, [-1, -1, 1, 1])


def test_fk_matches_mujoco(robot, mujoco_feet) -> None:
    model, kin = robot
    rng = np.random.default_rng(20)
    n = 25
    q = np.empty((n, C.N_LEGS, 3))
    q[..., 0] = rng.uniform(-0.7, 0.7, (n, C.N_LEGS))
    q[..., 1] = rng.uniform(-np.pi, np.pi, (n, C.N_LEGS))
    q[..., 2] = rng.uniform(-np.pi, np.pi, (n, C.N_LEGS))
    q = np.concatenate([np.zeros((1, C.N_LEGS, 3)), q])
    expected = mujoco_feet(model, q)
    assert np.abs(kin.foot_positions(q) - expected).max() <= 1e-9
    # The general chain (used for knee positions and the Jacobian) agrees too.
    assert np.abs(kin._chain(q)[0] - expected).max() <= 1e-9


def test_knee_positions_match_mujoco(robot) -> None:
    import mujoco

    model, kin = robot
    rng = np.random.default_rng(21)
    q = _random_q(rng, 5, kin)
    data = mujoco.MjData(model)
    base = model.body(C.BASE_BODY_NAME)
    adr = [int(model.jnt_qposadr[model.joint(n).id]) for n in C.JOINT_NAMES]
    kfe = [model.joint(f"{leg}_KFE").id for leg in C.LEG_NAMES]
    knees = kin.knee_positions(q)
    for k in range(len(q)):
        data.qpos[:] = model.qpos0
        data.qpos[:7] = (0, 0, 0, 1, 0, 0, 0)
        data.qpos[adr] = q[k].ravel()
        mujoco.mj_kinematics(model, data)
        mj = (data.xanchor[kfe] - data.xpos[base.id]) @ data.xmat[base.id].reshape(3, 3)
        np.testing.assert_allclose(knees[k], mj, atol=1e-9)


def test_ik_fk_identities(robot) -> None:
    _, kin = robot
    rng = np.random.default_rng(22)
    q = _random_q(rng, 400, kin)
    p = kin.foot_positions(q)
    res = kin.inverse(p)
    assert res.q.shape == q.shape and res.success.shape == q.shape[:-1]
    assert np.all(res.success)
    # IK∘FK = identity on the branch, FK∘IK = identity on reachable targets.
    assert np.abs(res.q - q).max() <= 1e-9
    assert np.abs(kin.foot_positions(res.q) - p).max() <= 1e-9
    assert res.residual.max() <= 1e-9


def test_ik_branch_sign_matches_knee_sign(robot) -> None:
    _, kin = robot
    rng = np.random.default_rng(23)
    res = kin.inverse(kin.foot_positions(_random_q(rng, 50, kin)))
    assert np.all(np.sign(res.q[..., 2]) == kin.knee_sign * kin.axis_sign[:, 2])


def test_front_legs_elbow_hind_legs_knee_at_nominal_stance(robot, nominal_feet) -> None:
    _, kin = robot
    feet = nominal_feet(kin)
    res = kin.inverse(feet)
    assert np.all(res.success)
    knee = kin.knee_positions(res.q)
    hip = kin.haa_pos + kin.hfe_offset  # HFE at zero HAA; HAA is ~0 at the nominal stance
    np.testing.assert_allclose(res.q[:, 0], 0.0, atol=1e-5)
    k, f = knee - hip, kin.foot_positions(res.q) - hip
    # Signed distance of the knee from the hip-foot line in the sagittal (x, z) plane;
    # > 0: knee behind the line (toward -x), < 0: in front.
    behind = k[:, 0] * f[:, 2] - k[:, 2] * f[:, 0]
    front = kin.haa_pos[:, 0] > 0
    assert np.all(behind[front] > 0.01), behind
    assert np.all(behind[~front] < -0.01), behind
    # The nominal foot is straight under HFE, so: front knees behind HFE, hind knees in front.
    np.testing.assert_allclose(f[:, 0], 0.0, atol=1e-5)
    assert np.all(k[front, 0] < -0.01) and np.all(k[~front, 0] > 0.01)


def test_straight_leg_round_trips(robot) -> None:
    _, kin = robot
    zero = np.zeros((C.N_LEGS, 3))
    res = kin.inverse(kin.foot_positions(zero))
    assert np.all(res.success)
    np.testing.assert_allclose(res.q, zero, atol=1e-9)


@pytest.mark.filterwarnings("error")  # no divide-by-zero / invalid-value warnings either
def test_target_on_haa_axis_fails_finite(robot) -> None:
    _, kin = robot
    res = kin.inverse(kin.haa_pos)
    assert not np.any(res.success)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.residual))
    assert np.all(res.residual > 0)
    assert np.all((res.q >= kin.q_min) & (res.q <= kin.q_max))


@pytest.mark.parametrize("beyond", [0.01, 0.3, 5.0])
def test_far_target_fails_with_residual_beyond_reach(robot, beyond: float) -> None:
    _, kin = robot
    lateral = kin.kfe_offset[:, 1] + kin.foot_offset[:, 1]
    target = kin.hip_positions + np.stack([np.zeros(C.N_LEGS), lateral, -(_reach(kin) + beyond)], axis=-1)
    res = kin.inverse(target)
    assert not np.any(res.success)
    assert np.all(np.isfinite(res.q))
    np.testing.assert_allclose(res.residual, beyond, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(res.residual, np.linalg.norm(kin.foot_positions(res.q) - target, axis=-1), atol=1e-12)


@pytest.mark.filterwarnings("error")
def test_joint_limits_respected(robot) -> None:
    _, kin = robot
    rng = np.random.default_rng(24)
    # Targets in a generous box around each leg, many of them out of reach or beyond the HAA range.
    n = 2000
    center = kin.hip_positions + np.array([0.0, 0.0, -0.35])
    p = center + rng.uniform([-0.8, -0.8, -0.8], [0.8, 0.8, 0.8], (n, C.N_LEGS, 3))
    res = kin.inverse(p)
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.residual))
    assert np.all(res.q >= kin.q_min) and np.all(res.q <= kin.q_max)
    # Reported success is honest, and some targets are unreachable.
    np.testing.assert_array_equal(res.success, np.linalg.norm(kin.foot_positions(res.q) - p, axis=-1) <= IK_TOLERANCE)
    assert 0 < res.success.sum() < res.success.size


def test_haa_beyond_limit_is_clamped(robot) -> None:
    _, kin = robot
    # A foot placed by an HAA angle past its limit on every leg (outward for the upper bound).
    q = np.zeros((C.N_LEGS, 3))
    q[:, 0] = kin.q_max[:, 0] + 0.4
    q[:, 1], q[:, 2] = 0.2, 0.5 * kin.knee_sign * kin.axis_sign[:, 2]
    p = kin.foot_positions(q)
    res = kin.inverse(p)
    assert not np.any(res.success)
    np.testing.assert_allclose(res.q[:, 0], kin.q_max[:, 0], atol=1e-12)
    assert np.all(res.q >= kin.q_min) and np.all(res.q <= kin.q_max)
    assert np.all(res.residual > 1e-3)
    q[:, 0] = kin.q_min[:, 0] - 0.4
    res = kin.inverse(kin.foot_positions(q))
    assert not np.any(res.success)
    np.testing.assert_allclose(res.q[:, 0], kin.q_min[:, 0], atol=1e-12)


def test_invalid_inputs_raise(robot) -> None:
    _, kin = robot
    good = kin.foot_positions(np.zeros((C.N_LEGS, 3)))
    bad = good.copy()
    bad[2, 1] = np.nan
    for fn in (kin.inverse, kin.foot_positions, kin.jacobian, kin.knee_positions):
        with pytest.raises(ValueError):
            fn(bad)
        with pytest.raises(ValueError):
            fn(np.full((C.N_LEGS, 3), np.inf))
        for shape in [(3,), (4,), (3, 3), (4, 2), (12,), (2, 4, 4), ()]:
            with pytest.raises(ValueError):
                fn(np.zeros(shape))


def test_batched_leading_dims(robot) -> None:
    _, kin = robot
    rng = np.random.default_rng(25)
    q = _random_q(rng, 35, kin).reshape(5, 7, C.N_LEGS, 3)
    p = kin.foot_positions(q)
    assert p.shape == (5, 7, 4, 3)
    res = kin.inverse(p)
    J = kin.jacobian(q)
    assert res.q.shape == (5, 7, 4, 3) and res.success.shape == (5, 7, 4) and res.residual.shape == (5, 7, 4)
    assert J.shape == (5, 7, 4, 3, 3)
    for i in range(5):
        for j in range(7):
            np.testing.assert_allclose(p[i, j], kin.foot_positions(q[i, j]), atol=1e-15)
            single = kin.inverse(p[i, j])
            np.testing.assert_allclose(res.q[i, j], single.q, atol=1e-15)
            np.testing.assert_array_equal(res.success[i, j], single.success)
            np.testing.assert_allclose(J[i, j], kin.jacobian(q[i, j]), atol=1e-15)


def test_jacobian_matches_finite_differences(robot) -> None:
    _, kin = robot
    rng = np.random.default_rng(26)
    q = _random_q(rng, 20, kin)
    q[..., 0] = rng.uniform(-0.7, 0.49, (20, C.N_LEGS))
    J = kin.jacobian(q)
    h = 1e-6
    for j in range(3):
        dq = np.zeros(3)
        dq[j] = h
        fd = (kin.foot_positions(q + dq) - kin.foot_positions(q - dq)) / (2 * h)
        assert np.abs(J[..., :, j] - fd).max() <= 1e-6, j


def test_from_model_rejects_tilted_axis() -> None:
    import mujoco

    from quadtrot_env.model import default_robot_path

    text = (
        default_robot_path()
        .read_text()
        .replace('<joint name="LH_KFE" class="kfe"/>', '<joint name="LH_KFE" class="kfe" axis="0 1 0.2"/>')
    )
    model = mujoco.MjModel.from_xml_string(text)
    with pytest.raises(ValueError, match="LH_KFE"):
        RobotKinematics.from_model(model)


def test_solve_fast_path_matches_inverse(robot, nominal_feet):
    """The env's fast path returns the same angles and the same clamp flag as ``inverse``."""
    _, kin = robot
    rng = np.random.default_rng(7)
    base = nominal_feet(kin)
    for scale in (0.02, 0.08, 0.4):  # reachable, near the boundary, far out of reach
        for _ in range(50):
            p = base + rng.uniform(-scale, scale, size=(4, 3))
            q, clamped = kin.solve(p)
            ref = kin.inverse(p)
            np.testing.assert_allclose(q, ref.q, atol=1e-12)
            assert clamped == (not bool(ref.success.all()))


def test_solve_rejects_wrong_shapes(robot, nominal_feet):
    """The compiled fast path does no bounds checks, so ``solve`` checks shapes first."""
    _, kin = robot
    p = nominal_feet(kin)
    with pytest.raises(ValueError, match=r"\(4, 3\).*p \(3, 3\)"):
        kin.solve(p[:3])
    with pytest.raises(ValueError, match=r"out \(12,\)"):
        kin.solve(p, out=np.empty(12))
    q, clamped = kin.solve(p.tolist())  # any array-like
    np.testing.assert_allclose(q, kin.inverse(p).q, atol=1e-12)
    assert not clamped


@pytest.mark.parametrize("method", ["foot_positions", "knee_positions", "jacobian", "shank_angular_velocity"])
def test_non_finite_joint_angles_are_refused_by_name(our_kin, method) -> None:
    q = np.zeros((4, 3))
    q[2, 1] = np.nan
    args = (q, np.zeros((4, 3))) if method == "shank_angular_velocity" else (q,)
    with pytest.raises(ValueError, match=r"^q must be finite; got nan at index \(2, 1\)$"):
        getattr(our_kin, method)(*args)
    if method == "shank_angular_velocity":
        with pytest.raises(ValueError, match=r"^qd must be finite; got inf at index \(0, 0\)$"):
            our_kin.shank_angular_velocity(np.zeros((4, 3)), np.full((4, 3), np.inf))
