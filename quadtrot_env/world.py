"""The world a robot trots in: the compiled model, and everything a scenario changes per episode.

:class:`World` builds the MjModel from the config (ground shape, contact sensors, actuator gains,
timestep), finds every id the step needs (:data:`~quadtrot_env.tables.MODEL_INDEX`), and at each
reset draws an :class:`Episode` from the robot's seeded generator, then writes it into that
robot's model fields: trunk mass and payload, friction, actuator stiffness, terrain heights. The
same code serves one robot (the fields of the env's own MjModel) and a batch (each simulation's
fields of a ``mujoco.batch.Batch``, see :mod:`quadtrot_env.physics`), so a seed fixes the same
episode in both.

The draws come in one fixed order per reset (the order of the fields of :class:`Episode`):
trunk mass scale, payload offset, friction, actuator gain scale, IMU latency, terrain (each only
when its scenario knob or domain randomisation asks for it), then the joint-angle noise of the
start pose and the push schedule. Below a ``payload_probability`` or ``push_probability`` of 1, one
uniform draw just before the payload offset or the push schedule says whether the episode gets it.
The IMU noise is drawn after them, reading by reading (:mod:`quadtrot_env.pipeline`). What is
drawn (pushes, mass properties, terrain) is :mod:`quadtrot_env.episode_draws`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from quadtrot_env import constants as C
from quadtrot_env.config import PHYSICS_TIMESTEP, QuadTrotConfig
from quadtrot_env.episode_draws import BodyInertia, Episode, PushSchedule, Terrain, draw, happens
from quadtrot_env.kinematics import RobotKinematics
from quadtrot_env.model import load_model
from quadtrot_env.rotations import quat_multiply, quat_to_rpy, rotation_y_quat
from quadtrot_env.tables import CONTACT_SLOT, MODEL_INDEX

_SINGLE_CONTACT_GROUND = {
    mujoco.mjtGeom.mjGEOM_PLANE,
    mujoco.mjtGeom.mjGEOM_SPHERE,
    mujoco.mjtGeom.mjGEOM_CAPSULE,
    mujoco.mjtGeom.mjGEOM_BOX,
}
"""Ground geom types that touch a ball foot at one point at most."""
START_CLEARANCE = 1e-3
"""Gap (m) between the lowest foot and the ground in the start pose."""


# --- the model ---------------------------------------------------------------------------------


def edit_ground(spec: mujoco.MjSpec, slope_deg: float, terrain_amplitude: float) -> None:
    """Shape the ground of ``spec`` before compiling: a ``terrain`` heightfield (flat until an
    episode fills it) when ``terrain_amplitude > 0``, then every worldbody geom tilted uphill
    along +x by ``slope_deg`` (static geoms are placed once, at compile time)."""
    if terrain_amplitude > 0:
        Terrain(terrain_amplitude).add_to(spec)
    if slope_deg:
        tilt = rotation_y_quat(-math.radians(slope_deg))
        for geom in spec.worldbody.geoms:
            geom.quat = quat_multiply(tilt, np.asarray(geom.quat, dtype=np.float64))


def foot_contact_sensor(leg: str) -> str:
    return f"{leg}_ground_contact"


def body_contact_sensor(body: str) -> str:
    return f"{body}_ground_contact"


_FOUND, _FORCE = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND), 1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE)


def contact_slots(spec: mujoco.MjSpec) -> int:
    """Most contacts a foot can have with the ground of ``spec``: one per plane, sphere, capsule or
    box, MuJoCo's per-pair maximum (``mjMAXCONPAIR``) per heightfield, mesh or other shape."""
    return sum(1 if g.type in _SINGLE_CONTACT_GROUND else mujoco.mjMAXCONPAIR for g in spec.worldbody.geoms)


def add_contact_sensors(spec: mujoco.MjSpec) -> None:
    """Ground-contact sensors, read by the step kernels from ``sensordata`` (MuJoCo's contact list
    itself is not reachable in a batch): per foot, :func:`contact_slots` slots of (contacts found,
    contact force in the contact frame, normal first), in contact-list order, so that the foot's
    normal force sums every contact as the list has them; per trunk and thigh, the number of its
    contacts with the ground. "Ground" is every geom of the world body."""
    slots = contact_slots(spec)
    for leg, geom in zip(C.LEG_NAMES, C.FOOT_GEOM_NAMES, strict=True):
        spec.add_sensor(
            name=foot_contact_sensor(leg),
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_GEOM,
            objname=geom,
            reftype=mujoco.mjtObj.mjOBJ_BODY,
            refname="world",
            intprm=[_FOUND | _FORCE, 0, slots],  # data, reduce = none (contact order), slots
        )
    for body in (C.BASE_BODY_NAME, *C.THIGH_BODY_NAMES):
        spec.add_sensor(
            name=body_contact_sensor(body),
            type=mujoco.mjtSensor.mjSENS_CONTACT,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            objname=body,
            reftype=mujoco.mjtObj.mjOBJ_BODY,
            refname="world",
            intprm=[_FOUND, 0, 1],
        )


def build_model(config: QuadTrotConfig, path: str | Path, offscreen: tuple[int, int] = (640, 480)) -> mujoco.MjModel:
    """The env's MjModel: the MJCF at ``path`` with the config's ground, the contact sensors, the
    physics timestep and the config's actuator gains and torque limit."""

    def edit(spec: mujoco.MjSpec) -> None:
        edit_ground(spec, config.slope_deg, config.terrain_amplitude)
        add_contact_sensors(spec)

    model = load_model(path, edit=edit)
    model.opt.timestep = PHYSICS_TIMESTEP
    model.actuator_gainprm[:, 0] = config.actuator_kp
    model.actuator_biasprm[:, :3] = (0.0, -config.actuator_kp, -config.actuator_kv)
    model.actuator_forcerange[:] = (-config.torque_limit, config.torque_limit)
    model.actuator_forcelimited[:] = 1
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, offscreen[0])
    model.vis.global_.offheight = max(model.vis.global_.offheight, offscreen[1])
    return model


@dataclass(frozen=True)
class ModelIds:
    """Ids and addresses of everything the step reads, looked up once by name (and checked)."""

    actuators: np.ndarray  # (12,) actuator id per joint, LF..RH × (HAA, HFE, KFE)
    joint_qpos: np.ndarray  # (12,) qpos address per joint
    joint_qvel: np.ndarray  # (12,) qvel address per joint
    free_qpos: int  # the base's free joint
    free_qvel: int
    base_body: int
    foot_geoms: np.ndarray  # (4,)
    ground_geoms: np.ndarray  # every geom of the world body
    contact_geoms: np.ndarray  # feet and ground: the geoms whose friction a scenario sets
    terrain: int | None  # the terrain heightfield's id
    index: np.ndarray  # MODEL_INDEX, int64

    @classmethod
    def of(cls, model: mujoco.MjModel, path: str | Path) -> ModelIds:
        m = model
        actuators = np.array([m.actuator(n).id for n in C.ACTUATOR_NAMES])
        if not np.all(m.actuator_biastype[actuators] == mujoco.mjtBias.mjBIAS_AFFINE):
            raise ValueError("every actuator must be a position actuator (affine bias)")
        joints = [m.joint(n) for n in C.JOINT_NAMES]
        base = m.body(C.BASE_BODY_NAME)
        if base.jntnum[0] < 1 or m.jnt_type[base.jntadr[0]] != mujoco.mjtJoint.mjJNT_FREE:
            raise ValueError(f"body {C.BASE_BODY_NAME!r} needs a free joint")
        ground = np.flatnonzero(m.geom_bodyid == 0)  # ground = any geom on the world body
        if len(ground) == 0:
            raise ValueError(f"model {path} has no ground: add a geom (e.g. {C.FLOOR_GEOM_NAME!r}) to worldbody")
        feet = np.array([m.geom(n).id for n in C.FOOT_GEOM_NAMES])

        def sensor(name: str) -> int:
            return int(m.sensor_adr[m.sensor(name).id])

        index = np.zeros(MODEL_INDEX.size, dtype=np.int64)
        columns = {
            "free_qpos": m.jnt_qposadr[base.jntadr[0]],
            "free_qvel": m.jnt_dofadr[base.jntadr[0]],
            "imu_quat": sensor(C.IMU_QUAT_SENSOR),
            "imu_gyro": sensor(C.IMU_GYRO_SENSOR),
            "foot_contact": [sensor(foot_contact_sensor(leg)) for leg in C.LEG_NAMES],
            "contact_slots": int(m.sensor_dim[m.sensor(foot_contact_sensor(C.LEG_NAMES[0])).id]) // CONTACT_SLOT.size,
            "body_contact": [sensor(body_contact_sensor(b)) for b in (C.BASE_BODY_NAME, *C.THIGH_BODY_NAMES)],
            "joint_qpos": [m.jnt_qposadr[j.id] for j in joints],
            "joint_qvel": [m.jnt_dofadr[j.id] for j in joints],
            "actuator": actuators,
        }
        for name, value in columns.items():
            index[MODEL_INDEX[name]] = value
        return cls(
            actuators=actuators,
            joint_qpos=index[MODEL_INDEX["joint_qpos"]].copy(),
            joint_qvel=index[MODEL_INDEX["joint_qvel"]].copy(),
            free_qpos=int(index[MODEL_INDEX.index("free_qpos")]),
            free_qvel=int(index[MODEL_INDEX.index("free_qvel")]),
            base_body=base.id,
            foot_geoms=feet,
            ground_geoms=ground,
            contact_geoms=np.concatenate([feet, ground]),
            terrain=m.hfield("terrain").id if _has_hfield(m, "terrain") else None,
            index=index,
        )


def _has_hfield(model: mujoco.MjModel, name: str) -> bool:
    return any(model.hfield(i).name == name for i in range(model.nhfield))


def imu_delay(latency: float, frame_skip: int) -> tuple[int, int]:
    """An IMU latency (s), rounded to physics steps, as ``(whole control steps of delay, substeps
    into the step at which the IMU is read)``; the second is 0 when the reading is at the step's end."""
    substeps = round(latency / PHYSICS_TIMESTEP)
    steps, rest = divmod(substeps, frame_skip)
    return steps, (frame_skip - rest if rest else 0)


class World:
    """The compiled model and the per-episode scenario machinery of one config (see the module doc).

    Args:
        config: the env's config.
        model: the model :func:`build_model` made for it.
        path: the MJCF it came from (for messages).
        kinematics: the robot's kinematics (its zero-angle feet fix the start pose).
    """

    def __init__(self, config: QuadTrotConfig, model: mujoco.MjModel, path: str | Path, kinematics: RobotKinematics):
        self.config = config
        self.ids = ModelIds.of(model, path)
        self.qpos0 = model.qpos0.copy()
        self.nominal_base = BodyInertia.of(model, self.ids.base_body)
        self.nominal_friction = model.geom_friction[:, 0].copy()
        self.home_feet = kinematics.foot_positions(np.zeros((C.N_LEGS, 3)))
        self.foot_radius = kinematics.foot_radius
        self.slope = math.radians(config.slope_deg)
        self.terrain = Terrain(config.terrain_amplitude) if config.terrain_amplitude > 0 else None
        self.edits_model = (
            config.domain_randomization
            or config.payload_mass > 0
            or config.friction is not None
            or self.terrain is not None
        )
        """Whether an episode writes model fields (else every episode runs on the model as built)."""

    @property
    def max_pushes(self) -> int:
        cfg = self.config
        return PushSchedule.count(cfg.push_force, cfg.push_interval, cfg.stand_duration, cfg.episode_duration)

    def imu_latency_bounds(self) -> tuple[float, float]:
        """Smallest and largest IMU latency (s) an episode can have."""
        cfg = self.config
        dr = cfg.randomization if cfg.domain_randomization else None
        if dr is not None and dr.imu_latency is not None:
            return dr.imu_latency
        return cfg.imu_latency, cfg.imu_latency

    def new_episode(self, rng: np.random.Generator) -> Episode:
        """Draw one episode from ``rng`` (see the module doc for the order)."""
        cfg = self.config
        body = friction = kp = latency = terrain = None
        if self.edits_model:
            dr = cfg.randomization if cfg.domain_randomization else None
            body = self.nominal_base.scaled(draw(rng, dr and dr.trunk_mass_scale, 1.0))
            if cfg.payload_mass > 0 and happens(rng, cfg.payload_probability):
                offset = rng.uniform(-cfg.payload_offset, cfg.payload_offset, size=2)
                body = body.with_point_mass(cfg.payload_mass, self.nominal_base.ipos + np.array([*offset, 0.0]))
            friction_range = cfg.friction or (dr.friction if dr else None)
            if friction_range is not None:
                friction = float(rng.uniform(*friction_range))
            kp = cfg.actuator_kp * draw(rng, dr and dr.actuator_gain_scale, 1.0)
            if dr and dr.imu_latency is not None:
                latency = float(rng.uniform(*dr.imu_latency))
            if self.terrain is not None:
                n = self.terrain.samples
                terrain = Terrain.sample(rng, n, n)
        noise = rng.uniform(-cfg.reset_noise_scale, cfg.reset_noise_scale, size=C.N_JOINTS)
        pushes = PushSchedule.empty()
        if cfg.push_force > 0 and happens(rng, cfg.push_probability):
            pushes = PushSchedule.sample(
                rng,
                cfg.push_force,
                cfg.push_duration,
                cfg.push_interval,
                cfg.stand_duration,
                cfg.episode_duration,
                cfg.push_force_min,
            )
        return Episode(body, friction, kp, latency, terrain, noise, pushes)

    def apply(self, episode: Episode, fields: Any) -> bool:
        """Write the episode's model fields into ``fields`` (an MjModel, or one simulation's fields of
        a batch); returns whether it wrote any (then the caller must run ``mj_setConst``)."""
        if not self.edits_model:
            return False
        ids = self.ids
        episode.body.write(fields, ids.base_body)
        friction = fields.geom_friction
        friction[:, 0] = self.nominal_friction
        if episode.friction is not None:
            friction[ids.contact_geoms, 0] = episode.friction
        fields.actuator_gainprm[ids.actuators, 0] = episode.actuator_kp
        fields.actuator_biasprm[ids.actuators, 1] = -episode.actuator_kp
        if episode.terrain is not None:
            t = ids.terrain
            n, k = int(fields.hfield_nrow[t]), int(fields.hfield_ncol[t])
            adr = int(fields.hfield_adr[t])
            fields.hfield_data[adr : adr + n * k] = episode.terrain.reshape(-1)
        return True

    def ground_height(self, fields: Any, xy: np.ndarray) -> np.ndarray:
        """Ground height (m) under world points ``(k, 2)``: slope plane plus terrain (as ``fields`` hold it)."""
        z = xy[:, 0] * math.tan(self.slope)
        if self.terrain is not None:
            t = self.ids.terrain
            n, k = int(fields.hfield_nrow[t]), int(fields.hfield_ncol[t])
            rx, ry, top, _ = fields.hfield_size[t]
            grid = fields.hfield_data[fields.hfield_adr[t] : fields.hfield_adr[t] + n * k].reshape(n, k)
            z = z + Terrain.heights_at(grid, (rx, ry), xy) * top + self.terrain.base_z
        return z

    def start_qpos(self, episode: Episode, fields: Any) -> np.ndarray:
        """The start pose: legs straight (plus the episode's joint noise), the lowest foot
        :data:`START_CLEARANCE` above the ground."""
        ids = self.ids
        qpos = self.qpos0.copy()
        ground = self.ground_height(fields, self.home_feet[:, :2] + qpos[ids.free_qpos : ids.free_qpos + 2])
        clearance = -self.home_feet[:, 2] + self.foot_radius + ground
        qpos[ids.free_qpos + 2] = float(np.max(clearance)) + START_CLEARANCE
        qpos[ids.joint_qpos] = episode.joint_noise
        return qpos

    def start_heading(self, qpos: np.ndarray) -> float:
        """Yaw (rad) of the start pose: the heading the commands refer to."""
        f = self.ids.free_qpos
        return float(quat_to_rpy(qpos[f + 3 : f + 7])[2])
