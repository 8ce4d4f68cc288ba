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

from quadtrot_env.observation import OBS_SLICES, observed_clock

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
        phase, progress = obs[:, OBS_SLICES["phase"]], obs[:, OBS_SLICES["stand_progress"]][:, 0]
        want_phase, want_progress = observed_clock(time, self.stand, self.period)
        tolerance = CLOCK_TOLERANCE * self.dt
        off = ~fresh & (np.abs(progress - want_progress) * self.stand > tolerance)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            raise ValueError(
                f"robot {i}: the observation's stand-up progress {progress[i]:.4g} is not the expected "
                f"{want_progress[i]:.4g} (the env's clock reads {progress[i] * self.stand:.4g} s, the controller's "
                f"{time[i]:.4g} s): the env's control step or stand-up differs from the controller's (control step "
                f"{self.dt:g} s, stand_duration {self.stand:g} s), or the state was not started at this episode's "
                f"first observation; {_REBUILD}"
            )
        turn = np.arctan2(
            phase[:, 0] * want_phase[:, 1] - phase[:, 1] * want_phase[:, 0],
            phase[:, 0] * want_phase[:, 0] + phase[:, 1] * want_phase[:, 1],
        )
        off = ~fresh & (want_progress == 1.0) & (np.abs(turn) / (2 * np.pi) * self.period > tolerance)
        if off.any():
            i = int(np.flatnonzero(off)[0])
            seen, want = (
                (np.arctan2(phase[i, 0], phase[i, 1]) / (2 * np.pi)) % 1.0,
                ((time[i] - self.stand) / self.period) % 1.0,
            )
            raise ValueError(
                f"robot {i}: the observation's gait phase {seen:.4g} is not the expected {want:.4g} (of a period, "
                f"{time[i] - self.stand:.4g} s into the trot): the env's gait period or control step differs from "
                f"the controller's (period {self.period:g} s, control step {self.dt:g} s); {_REBUILD}"
            )

    def _check_commands(self, command: np.ndarray) -> None:
        """A ValueError naming the first robot whose ``command`` ``(n, 3)`` (outside the env's own)
        the controller's gait cannot stride."""
        other = ~np.all((command >= self._own_low) & (command <= self._own_high), axis=1)
        if not other.any():
            return
        for value in np.unique(command[other], axis=0):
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
