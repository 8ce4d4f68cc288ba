"""Classical policies for QuadTrot-v0, with SB3's ``predict`` interface: the ladder
:class:`OpenLoopTrot` → :class:`PIAttitudeController` (the paper's, the reference policy) →
:class:`FootPlacementPI` (plus leg-odometry velocity feedback through the feet, and feet that follow
the slope the stance feet feel, and push recovery, :mod:`controllers.push_recovery`).

Importing it registers the PI reference as ``base_policy="pi"`` of the envs and FootPlacementPI as
``base_policy="foot-placement"``."""

from controllers.foot_placement import FootPlacementConfig, FootPlacementPI
from controllers.open_loop import OpenLoopTrot
from controllers.pi_attitude import PIAttitudeController, PIConfig
from controllers.push_recovery import PushRecoveryConfig
from quadtrot_env.base_policy import register_base_policy

__all__ = [
    "FootPlacementConfig",
    "FootPlacementPI",
    "OpenLoopTrot",
    "PIAttitudeController",
    "PIConfig",
    "PushRecoveryConfig",
]

register_base_policy("pi", PIAttitudeController)
register_base_policy("foot-placement", FootPlacementPI)
