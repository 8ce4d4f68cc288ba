"""What a classical controller reads from the observation to tell that it runs on the env it was
built for: the env's clock (stand-up progress, gait phase) against its own, and the command.

A controller's state carries the episode time it expects the next observation at. An observation
at time 0 (stand-up progress 0, which only a reset gives) starts a new episode; any other
observation whose clock differs from the controller's by more than :data:`CLOCK_TOLERANCE` of a
control step comes from an env with another control step, stand-up or gait period (or from an
episode the state was not started in), and a command the controller's gait cannot stride comes
from an env with another command. Each raises a ValueError at the first step that shows it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadtrot_env.observation import OBS_SLICES

CLOCK_TOLERANCE = 0.1
"""How far (in control steps) the observation's clock may be from the controller's."""
MAX_KNOWN_COMMANDS = 4096
"""Commands outside the env's own that a check remembers as reachable (the rest are checked again)."""

_REBUILD = "build the controller on the env it runs on"


def new_episodes(obs: np.ndarray) -> np.ndarray:
    """Rows ``(n,)`` of ``obs`` that are an episode's first observation (stand-up progress 0)."""
    return obs[:, OBS_SLICES["stand_progress"]][:, 0] == 0.0


class EnvCheck:
    """The clock and command checks of a controller built on ``core`` (an env's ``unwrapped``, a
    vector env or a :class:`~quadtrot_env.pipeline.TrotSetup`), for control step ``dt``."""

    def __init__(self, core: Any, dt: float) -> None:
        setup = getattr(core, "setup", core)
        self.dt = dt
        self.stand = float(core.config.stand_duration)
        self.period = float(core.gait.period)
        self._check_reachable = setup.check_reachable
        # The env's own commands (the joystick's ranges, checked at make time) pass without a check.
        own = core.sampler.corners() if hasattr(core, "sampler") else setup.command[None]
        self._own_low, self._own_high = np.min(own, axis=0), np.max(own, axis=0)
        self._reachable: set[bytes] = set()

    def check(self, obs: np.ndarray, time: np.ndarray, fresh: np.ndarray) -> None:
        """A ValueError when ``obs`` ``(n, obs)`` shows another env: its command out of the reach
        of the controller's gait, or (rows not ``fresh``) its clock away from the controller's
        ``time`` ``(n,)`` (s, the time the controller expects the observation at)."""
        self._check_commands(obs[:, OBS_SLICES["command"]])
        tolerance = CLOCK_TOLERANCE * self.dt
        progress = obs[:, OBS_SLICES["stand_progress"]][:, 0]
        want = np.minimum(time / self.stand, 1.0)
        off = ~fresh & (np.abs(progress - want) * self.stand > tolerance)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise ValueError(
                f"robot {i}: the observation's stand-up progress {progress[i]:.4g} is not the expected "
                f"{want[i]:.4g} (the env's clock reads {progress[i] * self.stand:.4g} s, the controller's "
                f"{time[i]:.4g} s): the env's control step or stand-up differs from the controller's (control step "
                f"{self.dt:g} s, stand_duration {self.stand:g} s), or the state was not started at this episode's "
                f"first observation; {_REBUILD}"
            )
        trotting = ~fresh & (want == 1.0)
        if trotting.any():
            self._check_phase(obs[:, OBS_SLICES["phase"]], time, trotting, tolerance)

    def _check_phase(self, phase: np.ndarray, time: np.ndarray, rows: np.ndarray, tolerance: float) -> None:
        """A ValueError when the gait phase ``phase`` ``(n, 2)`` (sin, cos) of a robot of ``rows``
        is more than ``tolerance`` (s) of the controller's period away from its ``time`` ``(n,)``."""
        period = self.period
        seen = (np.arctan2(phase[:, 0], phase[:, 1]) / (2 * np.pi)) % 1.0 * period  # s into the period
        want = np.maximum(time - self.stand, 0.0) % period
        off = rows & (np.abs((seen - want + 0.5 * period) % period - 0.5 * period) > tolerance)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise ValueError(
                f"robot {i}: the observation's gait phase {seen[i] / period:.4g} is not the expected "
                f"{want[i] / period:.4g} (of a period, {time[i] - self.stand:.4g} s into the trot): the env's gait "
                f"period or control step differs from the controller's (period {period:g} s, control step "
                f"{self.dt:g} s); {_REBUILD}"
            )

    def _check_commands(self, command: np.ndarray) -> None:
        """A ValueError naming the first robot whose ``command`` ``(n, 3)`` (outside the env's own)
        the controller's gait cannot stride."""
        other = ~np.all((command >= self._own_low) & (command <= self._own_high), axis=1)
        if not other.any():
            return
        values = command[other]
        for value in values if len(values) == 1 else np.unique(values, axis=0):
            key = value.tobytes()
            if key in self._reachable:
                continue
            try:
                self._check_reachable(value[None])
            except ValueError as error:
                i = int(np.flatnonzero(np.all(command == value, axis=1))[0])
                raise ValueError(
                    f"robot {i}: the observation's command is not one the env this controller was built for "
                    f"can walk: {error}; {_REBUILD}"
                ) from None
            if len(self._reachable) < MAX_KNOWN_COMMANDS:
                self._reachable.add(key)
