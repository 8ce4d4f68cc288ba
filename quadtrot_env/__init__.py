"""quadtrot: ANYmal C trotting in MuJoCo — the paper's classical pipeline as a Gymnasium benchmark.

Importing the package registers ``QuadTrot-v0`` and ``QuadTrotJoystick-v0``.
"""

# ruff: noqa: E402  (the GL backend is chosen before any import that may load mujoco)
from __future__ import annotations

# First: MuJoCo picks its OpenGL backend when first imported (see quadtrot_env.display).
from quadtrot_env.display import select_gl_backend

select_gl_backend()

from gymnasium.envs.registration import register, registry

from quadtrot_env.config import SCENARIOS, DomainRandomization, QuadTrotConfig, RewardScales
from quadtrot_env.env import QuadTrotEnv
from quadtrot_env.gait import FootPlanner, TrotGait, quintic_coefficients
from quadtrot_env.joystick import QuadTrotJoystickEnv, QuadTrotJoystickVectorEnv
from quadtrot_env.kinematics import PAPER_LEG, IKResult, RobotKinematics, geometric_ik, mdh_fk, mdh_transform
from quadtrot_env.model import default_scene_path, load_model, route_mujoco_warnings
from quadtrot_env.observation import OBSERVATION_STRUCTURE
from quadtrot_env.vector import QuadTrotVectorEnv

__version__ = "0.1.0"

route_mujoco_warnings()  # to logging, not to MUJOCO_LOG.TXT in the user's current directory

ENV_ID = "QuadTrot-v0"
JOYSTICK_ENV_ID = "QuadTrotJoystick-v0"
MAX_EPISODE_STEPS = 900
"""Steps of the default episode (9 s at 100 Hz). The id is registered without a ``TimeLimit``: the
env truncates itself after ``episode_duration`` s, and ``env.spec.max_episode_steps`` says how many
steps that is for the kwargs given. ``gymnasium.make_vec`` builds the native
:class:`~quadtrot_env.vector.QuadTrotVectorEnv` (its ``vector_entry_point``)."""

if ENV_ID not in registry:
    register(
        id=ENV_ID,
        entry_point="quadtrot_env.env:QuadTrotEnv",
        vector_entry_point="quadtrot_env.vector:QuadTrotVectorEnv",
        max_episode_steps=None,
    )
if JOYSTICK_ENV_ID not in registry:
    register(
        id=JOYSTICK_ENV_ID,
        entry_point="quadtrot_env.joystick:QuadTrotJoystickEnv",
        vector_entry_point="quadtrot_env.joystick:QuadTrotJoystickVectorEnv",
        max_episode_steps=None,
    )

__all__ = [
    "ENV_ID",
    "JOYSTICK_ENV_ID",
    "OBSERVATION_STRUCTURE",
    "PAPER_LEG",
    "SCENARIOS",
    "DomainRandomization",
    "FootPlanner",
    "IKResult",
    "QuadTrotConfig",
    "QuadTrotEnv",
    "QuadTrotJoystickEnv",
    "QuadTrotJoystickVectorEnv",
    "QuadTrotVectorEnv",
    "RewardScales",
    "RobotKinematics",
    "TrotGait",
    "default_scene_path",
    "geometric_ik",
    "load_model",
    "mdh_fk",
    "mdh_transform",
    "quintic_coefficients",
]
