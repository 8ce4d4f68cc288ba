"""The shipped MJCF and ``load_model``: names, geometry and mass against the Menagerie reference,
a short physics run, and the loader's error handling."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from quadtrot_env import constants as C
from quadtrot_env.model import default_robot_path, default_scene_path, load_model

IMU_SENSORS = (
    (C.IMU_QUAT_SENSOR, mujoco.mjtSensor.mjSENS_FRAMEQUAT),
    (C.IMU_GYRO_SENSOR, mujoco.mjtSensor.mjSENS_GYRO),
    (C.IMU_ACC_SENSOR, mujoco.mjtSensor.mjSENS_ACCELEROMETER),
)


def _sensor_names(model: mujoco.MjModel) -> set[str]:
    return {model.sensor(i).name for i in range(model.nsensor)}


def _assert_imu_sensors_on_site(model: mujoco.MjModel):
    """Each IMU sensor exists with its type, attached to the ``imu`` site; returns the site."""
    imu = model.site(C.IMU_SITE_NAME)
    for name, kind in IMU_SENSORS:
        sensor = model.sensor(name)
        assert sensor.type[0] == kind, name
        assert sensor.objtype[0] == mujoco.mjtObj.mjOBJ_SITE, name
        assert sensor.objid[0] == imu.id, name
    return imu


# --------------------------------------------------------------------------------------------
# The shipped scene
# --------------------------------------------------------------------------------------------


def test_default_scene_exists_and_loads() -> None:
    path = default_scene_path()
    assert path.is_file(), path
    assert default_robot_path().is_file()
    model = load_model(path)
    assert model.nu == C.N_JOINTS == 12
    assert [model.actuator(i).name for i in range(model.nu)] == list(C.ACTUATOR_NAMES)
    # Every actuator drives the joint of the same name.
    for i in range(model.nu):
        assert model.joint(int(model.actuator_trnid[i, 0])).name == model.actuator(i).name
    # The floor comes with the scene.
    assert model.geom(C.FLOOR_GEOM_NAME).id >= 0


def test_default_model_has_keyframe_sensors_and_site(our_model: mujoco.MjModel) -> None:
    keys = [our_model.key(i).name for i in range(our_model.nkey)]
    assert "home" in keys
    imu = _assert_imu_sensors_on_site(our_model)
    # The IMU site sits on the base body.
    assert our_model.site_bodyid[imu.id] == our_model.body(C.BASE_BODY_NAME).id


def test_home_keyframe_is_zero_angles_with_feet_just_above_floor(our_model: mujoco.MjModel, mujoco_feet) -> None:
    key = our_model.key("home")
    for name in C.JOINT_NAMES:
        assert key.qpos[our_model.jnt_qposadr[our_model.joint(name).id]] == 0.0, name
    np.testing.assert_array_equal(key.ctrl, np.zeros(our_model.nu))
    # Straight legs: the foot spheres' bottoms are within 5 mm above the floor at the home height.
    base_z = key.qpos[2]
    feet = mujoco_feet(our_model, np.zeros((C.N_LEGS, 3)))
    radius = our_model.geom_size[[our_model.geom(n).id for n in C.FOOT_GEOM_NAMES], 0]
    clearance = base_z + feet[:, 2] - radius
    assert np.all(clearance >= 0.0) and np.all(clearance < 5e-3), clearance


# --------------------------------------------------------------------------------------------
# Against the Menagerie reference
# --------------------------------------------------------------------------------------------


def _joint_samples(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = np.empty((n, C.N_LEGS, 3))
    q[..., 0] = rng.uniform(-0.45, 0.45, (n, C.N_LEGS))
    q[..., 1] = rng.uniform(-1.2, 1.2, (n, C.N_LEGS))
    q[..., 2] = rng.uniform(-2.0, 2.0, (n, C.N_LEGS))
    return q


def test_foot_positions_match_reference(our_model, reference_model, mujoco_feet) -> None:
    q = np.concatenate([np.zeros((1, C.N_LEGS, 3)), _joint_samples(20, seed=1)])
    ours = mujoco_feet(our_model, q)
    ref = mujoco_feet(reference_model, q)
    err = np.linalg.norm(ours - ref, axis=-1)
    assert err.max() <= 2e-3, (
        f"worst foot mismatch {err.max() * 1000:.3f} mm at sample {np.unravel_index(err.argmax(), err.shape)}"
    )
    # The samples actually move the feet (the comparison is not trivially at one pose).
    assert np.ptp(ref[..., 2]) > 0.2


def test_total_mass_matches_reference(our_model, reference_model) -> None:
    ours, ref = mujoco.mj_getTotalmass(our_model), mujoco.mj_getTotalmass(reference_model)
    assert ours == pytest.approx(ref, rel=0.02)
    assert 40.0 < ref < 50.0  # the reference is ANYmal C (44.97 kg)


def test_joint_ranges_match_reference(our_model, reference_model) -> None:
    for name in C.JOINT_NAMES:
        ours, ref = our_model.joint(name), reference_model.joint(name)
        assert bool(ours.limited[0]) == bool(ref.limited[0]), name
        np.testing.assert_allclose(ours.range, ref.range, atol=1e-6, err_msg=name)


# --------------------------------------------------------------------------------------------
# Physics
# --------------------------------------------------------------------------------------------


def test_noisy_position_control_is_warning_free_and_finite(our_model: mujoco.MjModel) -> None:
    model = our_model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(1234)
    steps = round(1.0 / model.opt.timestep)
    for _ in range(steps):
        data.ctrl[:] = rng.normal(0.0, 0.05, model.nu)
        mujoco.mj_step(model, data)
    warnings = {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(len(data.warning))}
    assert all(n == 0 for n in warnings.values()), warnings
    for field in ("qpos", "qvel", "qacc", "sensordata", "actuator_force"):
        assert np.all(np.isfinite(getattr(data, field))), field
    assert data.time == pytest.approx(1.0)
    # The robot is still standing: base high and upright, feet in contact with the floor.
    assert data.qpos[2] > 0.45, data.qpos[2]
    assert abs(data.qpos[3]) > 0.98, data.qpos[3:7]
    floor = model.geom(C.FLOOR_GEOM_NAME).id
    feet = {model.geom(n).id for n in C.FOOT_GEOM_NAMES}
    touching = {int(g) for c in data.contact[: data.ncon] for g in (c.geom1, c.geom2) if floor in (c.geom1, c.geom2)}
    assert feet <= touching


# --------------------------------------------------------------------------------------------
# load_model: errors and added sensors
# --------------------------------------------------------------------------------------------


def test_load_model_missing_path_raises_with_path(tmp_path: Path) -> None:
    missing = tmp_path / "no_such_robot.xml"
    with pytest.raises(FileNotFoundError) as exc:
        load_model(missing)
    assert str(missing) in str(exc.value)


@pytest.mark.parametrize(
    "renames, missing",
    [
        ({'<joint name="RH_KFE"': '<joint name="RH_KNEE"', 'joint="RH_KFE"': 'joint="RH_KNEE"'}, "RH_KFE"),
        ({'name="LF_foot"': 'name="LF_toe"'}, "LF_foot"),
        ({'body name="RF_THIGH"': 'body name="RF_UPPER"'}, "RF_THIGH"),
        (
            {
                'site name="imu"': 'site name="imu_site"',
                'objname="imu"': 'objname="imu_site"',
                'site="imu"': 'site="imu_site"',
            },
            "imu",
        ),
    ],
    ids=["joint", "foot_geom", "thigh_body", "imu_site"],
)
def test_load_model_missing_name_raises_value_error(tmp_path: Path, renames: dict[str, str], missing: str) -> None:
    text = default_robot_path().read_text()
    for old, new in renames.items():
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "anymal_c_renamed.xml"
    path.write_text(text)
    mujoco.MjModel.from_xml_path(str(path))  # still a valid MJCF: only the name is wrong
    with pytest.raises(ValueError, match=missing):
        load_model(path)


def test_load_model_missing_actuator_raises_value_error(tmp_path: Path) -> None:
    text = default_robot_path().read_text()
    line = '<position class="anymal_c" name="LH_HFE" joint="LH_HFE"/>'
    assert text.count(line) == 1
    path = tmp_path / "anymal_c_no_actuator.xml"
    path.write_text(text.replace(line, "").replace('ctrl="0 0 0  0 0 0  0 0 0  0 0 0"', ""))
    with pytest.raises(ValueError, match="LH_HFE"):
        load_model(path)


def test_load_model_robot_file_alone(tmp_path: Path) -> None:
    model = load_model(default_robot_path())
    assert model.nu == 12
    assert {name for name, _ in IMU_SENSORS} <= _sensor_names(model)


def test_load_model_adds_imu_sensors_to_reference(reference_xml_path: Path, reference_model) -> None:
    raw = mujoco.MjModel.from_xml_path(str(reference_xml_path))
    assert not ({name for name, _ in IMU_SENSORS} & _sensor_names(raw)), "reference unexpectedly has IMU sensors"
    _assert_imu_sensors_on_site(reference_model)
    # The added framequat works: it reads the base orientation (rotated 180 deg about z).
    data = mujoco.MjData(reference_model)
    mujoco.mj_forward(reference_model, data)
    quat = data.sensor(C.IMU_QUAT_SENSOR).data
    base_quat = data.xquat[reference_model.body(C.BASE_BODY_NAME).id]
    assert min(np.abs(quat - base_quat).max(), np.abs(quat + base_quat).max()) < 1e-9
    assert reference_model.nu == 12
