"""Classical policies for QuadTrot-v0, with SB3's ``predict`` interface: the ladder
:class:`OpenLoopTrot` → :class:`PIAttitudeController` (the paper's, the reference policy) →
:class:`FootPlacementPI` (plus leg-odometry velocity feedback through the feet, and feet that follow
the slope the stance feet feel)."""

from controllers.foot_placement import FootPlacementConfig, FootPlacementPI
from controllers.open_loop import OpenLoopTrot
from controllers.pi_attitude import PIAttitudeController, PIConfig

__all__ = ["FootPlacementConfig", "FootPlacementPI", "OpenLoopTrot", "PIAttitudeController", "PIConfig"]
