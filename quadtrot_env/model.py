"""Loading and validating ANYmal-like MuJoCo models.

Any MJCF works if it has the joints ``{LF,RF,LH,RH}_{HAA,HFE,KFE}``, foot geoms ``{leg}_foot``,
a ``base`` body with a free joint, an ``imu`` site and one position actuator per joint. IMU
sensors (``imu_quat`` framequat, ``imu_gyro``, ``imu_acc``) are added on the ``imu`` site when
the file lacks them, so models without sensors (such as the Menagerie reference) work unchanged.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import mujoco

from quadtrot_env import constants as C

MUJOCO_LOGGER = logging.getLogger("quadtrot_env.mujoco")
"""Where MuJoCo's warnings go once :func:`route_mujoco_warnings` ran (importing quadtrot_env runs it)."""


def route_mujoco_warnings() -> None:
    """Send MuJoCo's warnings (e.g. a diverging simulation) to :data:`MUJOCO_LOGGER` instead of
    MuJoCo's default handler, which prints them and appends them to ``MUJOCO_LOG.TXT`` in the
    current directory. A warning handler installed before (the user's own) is left in place."""
    if mujoco.get_mju_user_warning() is None:
        mujoco.set_mju_user_warning(_log_mujoco_warning)


def _log_mujoco_warning(message: str) -> None:
    MUJOCO_LOGGER.warning("MuJoCo: %s", message)


_SCENE_FILE = "scene.xml"
_ROBOT_FILE = "anymal_c.xml"


def assets_dir() -> Path:
    """Folder holding the shipped MJCF: ``quadtrot_env/assets`` when installed (the wheel maps the
    repository's ``assets/`` there), else ``assets/`` beside the package in a source checkout."""
    here = Path(__file__).resolve().parent
    installed = here / "assets"
    return installed if (installed / _SCENE_FILE).is_file() else here.parent / "assets"


def default_scene_path() -> Path:
    """Path of the shipped ``scene.xml`` (ANYmal C on a flat floor)."""
    return assets_dir() / _SCENE_FILE


def default_robot_path() -> Path:
    """Path of the shipped robot-only ``anymal_c.xml``."""
    return assets_dir() / _ROBOT_FILE


def _require(model_names: set[str], wanted: tuple[str, ...] | list[str], kind: str, path: Path) -> None:
    missing = [n for n in wanted if n not in model_names]
    if missing:
        raise ValueError(f"model {path} lacks required {kind} {missing}")


def _add_missing_imu_sensors(spec: mujoco.MjSpec) -> None:
    present = {s.name for s in spec.sensors}
    kinds = (
        (C.IMU_QUAT_SENSOR, mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        (C.IMU_GYRO_SENSOR, mujoco.mjtSensor.mjSENS_GYRO),
        (C.IMU_ACC_SENSOR, mujoco.mjtSensor.mjSENS_ACCELEROMETER),
    )
    for name, kind in kinds:
        if name not in present:
            spec.add_sensor(name=name, type=kind, objtype=mujoco.mjtObj.mjOBJ_SITE, objname=C.IMU_SITE_NAME)


def load_model(path: str | Path | None = None, edit: Callable[[mujoco.MjSpec], None] | None = None) -> mujoco.MjModel:
    """Compile an ANYmal-like MJCF and check it has every name quadtrot needs.

    Args:
        path: MJCF file; ``None`` loads :func:`default_scene_path`.
        edit: optional change to the spec before compiling (e.g. adding terrain).

    Returns:
        The compiled model, with the IMU sensors added if the file lacked them.

    Raises:
        FileNotFoundError: the file does not exist (the message names the path).
        ValueError: a required joint, geom, body, site or actuator is missing (named).
    """
    path = Path(default_scene_path() if path is None else path).expanduser()
    spec = load_spec(path)
    if edit is not None:
        edit(spec)
    model = spec.compile()
    actuated = {model.joint(int(model.actuator_trnid[i, 0])).name for i in range(model.nu)}
    _require(actuated, C.JOINT_NAMES, "actuated joints", path)
    return model


def load_spec(path: str | Path | None = None) -> mujoco.MjSpec:
    """The validated, editable :class:`mujoco.MjSpec` of an ANYmal-like MJCF (before compiling),
    with the IMU sensors added; :func:`load_model` compiles it.

    Raises:
        FileNotFoundError: the file does not exist (the message names the path).
        ValueError: a required joint, geom, body, site or actuator is missing (named).
    """
    path = Path(default_scene_path() if path is None else path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"MJCF model file not found: {path}")
    spec = mujoco.MjSpec.from_file(str(path))
    _require({j.name for j in spec.joints}, C.JOINT_NAMES, "joints", path)
    _require({g.name for g in spec.geoms}, C.FOOT_GEOM_NAMES, "foot geoms", path)
    _require({b.name for b in spec.bodies}, (C.BASE_BODY_NAME, *C.THIGH_BODY_NAMES), "bodies", path)
    _require({s.name for s in spec.sites}, (C.IMU_SITE_NAME,), "sites", path)
    _add_missing_imu_sensors(spec)
    return spec
