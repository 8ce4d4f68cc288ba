"""Classical policies for QuadTrot-v0, with SB3's ``predict`` interface."""

from controllers.open_loop import OpenLoopTrot
from controllers.pi_attitude import PIAttitudeController, PIConfig

__all__ = ["OpenLoopTrot", "PIAttitudeController", "PIConfig"]
