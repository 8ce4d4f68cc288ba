"""Push recovery of :class:`~controllers.FootPlacementPI` on slow trots: one detector, one recovery.

On a slow trot (the paper's 2 s one) each diagonal pair stands alone for most of a half period, and
a swing foot comes down to catch the body only once a second. A push in the hand-over or the early
swing, towards the side of a foot that is lifting, tips the body about the support diagonal onto a
leg rising away from the ground; a robot that does get both feet of one side down rolls over that
edge once the push's kinetic energy outweighs the lift of its centre of mass over the edge
(:func:`tip_over_lift`). :class:`PushRecovery` sees the push and, for a while after it, changes how
the controller steps. It acts only on trots of period ``min_period`` or more: a fast trot's swing is
over before the body can fall, and it steps quickly already. Everything here reads only what a
real robot measures (the IMU, the joint encoders, the foot contacts, the command).

**Seeing a push** (``push_tilt``, ``push_speed``, ``push_speed_time``, ``push_speed_window``). A push
is seen on a step where the IMU's roll or pitch passes ``push_tilt``, or where the leg odometry has
read the body more than ``push_speed`` off its planned velocity (the command plus the sway's weave)
at every foot on the ground for ``push_speed_time``. Each foot's own estimate counts, not their
mean: a foot that lands or slips reads a speed of its own, a push moves the body over all of them.
The odometry sees a push within its first tenth of a second, the tilt often only after it is over.
It is armed only in the first ``push_speed_window`` of each half period (late in a swing the body
rocks onto the landing feet and every foot reads large errors at once), and only where the quick
steps can follow (slow, straight-ahead trots). Every part below restarts its own hold on a step
where a push is seen.

**Brace** (``brace_drop``, ``brace_release``, ``brace_progress``, ``brace_until``,
``brace_step_out``). A foot in the first ``brace_progress`` of its airborne time whose corner of the
body has sunk by more than ``brace_drop`` (from the IMU tilt at the nominal foot) stays on the
ground, loaded like a stance foot and moving back as one, and the PI compensates it as a stance leg,
so that it pushes its corner back up instead of leaving. It lets go once the sink is below
``brace_release`` of the threshold, or at ``brace_until`` of the airborne time, and swings the rest of
the way; the step in its offset at the release fades out over the rest of the swing
(:meth:`PushRecovery.fade_release`). ``brace_step_out`` sets a braced foot down that far further out
to the side (off by default).

**Lower lean limit** (``lean_limit``, ``lean_hold``). For ``lean_hold`` s after a push the PI clips
its stance legs' lean at ``lean_limit`` instead of its own ``max_correction``: the full lean,
saturating the foot offsets, rocks a pushed robot until it falls, while a lower limit all the time
costs the undisturbed trot its attitude (the lean is also how the roll loop moves the body over its
support).

**Stance widening** (``widening_x``, ``widening_y``, ``widen_hold``). For ``widen_hold`` s after a
push every foot lands that much further ahead of (front) or behind (hind) and out to the side of the
plan's stance, through the Raibert placement (blended in over its next swing, held through its
stance), which moves the edges the body would roll over outwards. It takes effect from the step
after the push. Not all the time: splayed feet drag through the start of their swings and break the
undisturbed trot. Like the lower lean limit it belongs with the PI's per-leg compensation: without
``per_leg`` neither hold starts.

**Quick steps** (``quick_steps``, ``quick_hold``, ``quick_ramp``). For ``quick_hold`` s after a push,
on straight-ahead commands, the controller follows the trot of ``quick_steps`` times the cadence at
the same speed (period ``T0/k``, step length ``s/k``) instead of the plan's, through the offsets,
so that a lifted foot is down again within a tenth of a second. An odd ``k`` keeps the two trots in
phase at every switch of the pairs, so the controller goes over where both have the same feet in
the air, and back, blending over ``quick_ramp``. Everything downstream follows the quick trot
meanwhile (the PI's stance and swing legs, the odometry's stance feet, the placement, the brace).
Not under sideways or turning commands, whose strides the env times to the plan.

**Softer integral** (``ki_scale``). While the quick steps are wanted, the PI integrates at
``ki_scale`` of its ``ki``: its integral-dominated loop lags the tilt, and with the quick trot's
frequent touch-downs the pushed robot otherwise goes on rocking. All the time it would cost the
undisturbed trot its attitude.

Order within a control step: :meth:`PushRecovery.update` runs once, first, and decides the step (a
:class:`RecoveryStep`, written to the recovery's fields of the state); the PI's hooks
(:meth:`PushRecovery.lean_limit`, :meth:`PushRecovery.integral_gain`, :meth:`PushRecovery.kept_down`)
read that decision back from the state; :meth:`PushRecovery.fade_release` smooths the step's final
offsets where a brace let go.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from controllers.pi_attitude import _blend
from controllers.state import StateLayout
from quadtrot_env import constants as C
from quadtrot_env.gait import FootPlanner
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.odometry import heading_frame
from quadtrot_env.validation import Bound, check_fields

RECOVERY_STATE = StateLayout(
    {
        "brace": (C.N_LEGS,),  # per leg: a lifting foot is kept on the ground
        "brace_feet": (C.N_LEGS, 3),  # per leg: where it is kept (m, {B}, planned feet less the sway)
        "release": (C.N_LEGS, 3),  # per leg: the offset's step at its release, faded out over the swing (m)
        "release_progress": (C.N_LEGS,),  # per leg: airborne progress at its release (1: not released this swing)
        "last_offset": (C.N_LEGS, 3),  # per leg: the last step's offset (m)
        "lean_left": (),  # time left (s) on the lower lean limit
        "widen_left": (),  # time left (s) on the wider stance
        "quick_left": (),  # time left (s) on the quick steps (and the softer integral)
        "quick_weight": (),  # how far (0-1) the controller has gone over to the quick trot
        "kick_steps": (),  # steps in a row every foot on the ground has read the body ``push_speed`` off its plan
    },
    flags=("brace",),
)
"""The recovery's per-robot state, by name (appended to the controller's)."""

RECOVERY_BOUNDS: dict[str, Bound] = {
    "min_period": Bound(0.0, 100.0, "s"),
    "push_tilt": Bound(0.0, math.pi, "rad"),
    "push_speed": Bound(0.0, 100.0, "m/s"),
    "push_speed_time": Bound(0.0, 10.0, "s"),
    "push_speed_window": Bound(0.0, 1.0),
    "brace_drop": Bound(0.0, 1.0, "m"),
    "brace_release": Bound(0.0, 1.0),
    "brace_progress": Bound(0.0, 1.0),
    "brace_until": Bound(0.0, 1.0),
    "brace_step_out": Bound(0.0, 1.0, "m"),
    "lean_limit": Bound(0.0, 1.0, "rad"),
    "lean_hold": Bound(0.0, 100.0, "s"),
    "widening_x": Bound(0.0, 1.0, "m"),
    "widening_y": Bound(0.0, 1.0, "m"),
    "widen_hold": Bound(0.0, 100.0, "s"),
    "quick_steps": Bound(1, 99, integer=True),
    "quick_hold": Bound(0.0, 100.0, "s"),
    "quick_ramp": Bound(0.0, 10.0, "s", open_low=True),
    "ki_scale": Bound(0.0, 1.0),
}
"""Allowed values of :class:`PushRecoveryConfig`'s fields."""


@dataclass(frozen=True)
class PushRecoveryConfig:
    """Settings of :class:`PushRecovery` (module doc; lengths in m, times in s, angles in rad).

    Each part has a setting that switches it off: ``push_speed = 0`` (the odometry trigger),
    ``brace_drop = 0`` (the brace), ``lean_limit`` equal to the PI's ``max_correction``,
    ``widening_x = widening_y = 0``, ``quick_steps = 1`` (the quick steps, and with them the
    odometry trigger and the softer integral), ``ki_scale = 1``."""

    min_period: float = 1.0
    push_tilt: float = 0.07
    push_speed: float = 0.45
    push_speed_time: float = 0.02
    push_speed_window: float = 0.55
    brace_drop: float = 0.012
    brace_release: float = 0.5
    brace_progress: float = 0.3
    brace_until: float = 0.5
    brace_step_out: float = 0.0
    lean_limit: float = 0.10
    lean_hold: float = 0.6
    widening_x: float = 0.05
    widening_y: float = 0.07
    widen_hold: float = 4.0
    quick_steps: int = 5
    quick_hold: float = 4.0
    quick_ramp: float = 0.1
    ki_scale: float = 0.25

    def __post_init__(self) -> None:
        check_fields(self, "PushRecoveryConfig.", RECOVERY_BOUNDS)
        if self.quick_steps % 2 == 0:
            raise ValueError(f"PushRecoveryConfig.quick_steps must be odd (1: off); got {self.quick_steps!r}")


@dataclass(frozen=True)
class RecoveryStep:
    """What :meth:`PushRecovery.update` decided for one control step (arrays over robots ``n``)."""

    now: dict[str, np.ndarray]
    """The time-only terms the controller follows (the plan's, blended towards the quick trot's),
    with ``shift (n, 4, 3)``: the blended feet less the plan's (m, {B})."""
    push_seen: np.ndarray
    """``(n,)``: a push is seen on this step (IMU tilt or leg odometry)."""
    lean_limit: np.ndarray
    """``(n,)`` (rad): the stance legs' lean limit."""
    integral_gain: np.ndarray
    """``(n,)`` (1/s): the attitude PI's integral gain."""
    widening: np.ndarray
    """``(n, 4, 2)`` (m): where the feet land outside the plan's stance."""
    braced: np.ndarray
    """``(n, 4)``: lifting feet kept on the ground."""
    released: np.ndarray
    """``(n, 4)``: feet let go by the brace on this step."""
    on_quick_trot: np.ndarray | None
    """``(n,)``: robots that have gone over to the quick trot (``None``: none can be)."""


@dataclass(frozen=True)
class RecoveryStatus:
    """The recovery's state of each robot after a step, by name (for benchmarks and tests)."""

    odometry_push: np.ndarray
    """``(n,)``: the leg odometry's trigger fired on the last step."""
    lean_left: np.ndarray
    """``(n,)`` (s): time left on the lower lean limit."""
    widen_left: np.ndarray
    """``(n,)`` (s): time left on the wider stance."""
    quick_left: np.ndarray
    """``(n,)`` (s): time left on the quick steps (and the softer integral)."""
    quick_weight: np.ndarray
    """``(n,)``: how far (0-1) the controller has gone over to the quick trot."""
    braced: np.ndarray
    """``(n, 4)``: lifting feet kept on the ground."""

    @property
    def recovering(self) -> np.ndarray:
        """``(n,)``: some hold of the recovery (lean limit, widening, quick steps) is running."""
        return (self.widen_left > 0) | (self.lean_left > 0) | (self.quick_left > 0)


def tip_over_lift(edge: float, height: float) -> float:
    """How far (m) the centre of mass rises as the body turns over a support edge ``edge`` m out
    from under it at ``height`` m: the energy a push must bring to tip it, per unit weight."""
    return math.hypot(edge, height) - height


TimeTerms = Callable[..., dict[str, np.ndarray]]


class PushRecovery:
    """The push detector and recovery of one controller (module doc).

    Args:
        config: the settings.
        controller: the :class:`~controllers.FootPlacementPI` it serves; read once (its ``dt``,
            ``gait``, ``planner``, ``nominal`` feet, ``stand_duration``, ``max_offset``, PI
            ``config``, ``layout``), and its time-only terms, ``_at`` (the plan's) and
            ``_time_terms`` (any planner's), are used each step.
    """

    layout = RECOVERY_STATE

    def __init__(self, config: PushRecoveryConfig, controller: Any) -> None:
        self.config = cfg = config
        self.dt = controller.dt
        self.gait = controller.gait
        self.stand_duration = controller.stand_duration
        self.nominal = controller.nominal
        self.state_layout = controller.layout  # the whole state this recovery's fields are part of
        self._plan_at: TimeTerms = controller._at
        self._terms_at: TimeTerms = controller._time_terms
        pi = controller.config
        self.ki, self.max_correction = pi.ki, pi.max_correction
        slow = self.gait.period >= cfg.min_period
        for name in ("widening_x", "widening_y", "brace_step_out"):
            if getattr(cfg, name) > controller.max_offset:
                raise ValueError(
                    f"PushRecoveryConfig.{name} must be in [0, max_foot_offset = {controller.max_offset}] m; "
                    f"got {getattr(cfg, name)!r}"
                )
        outward = np.sign(self.nominal[:, :2])  # (4, 2): +1 where a foot stands ahead of / left of the base
        self.widening = outward * np.array([cfg.widening_x, cfg.widening_y]) * slow
        """``(4, 2)`` (m): each foot's landing offset while the stance is widened (zero where off)."""
        self.holds_on = pi.per_leg  # the lean limit and the widening act through the per-leg PI
        self._step_out = outward[:, 1] * cfg.brace_step_out  # (4,) m along y
        self.brace_on = cfg.brace_drop > 0 and slow
        self.quick_on = slow and cfg.quick_steps > 1
        k = cfg.quick_steps
        quick_gait = replace(self.gait, period=self.gait.period / k, step_length=self.gait.step_length / k)
        self.quick_planner: FootPlanner = replace(controller.planner, gait=quick_gait)
        """The quick steps' trot: ``quick_steps`` times the cadence at the same speed."""
        self.softer_integral = self.quick_on and cfg.ki_scale < 1
        self.kick_on = self.quick_on and cfg.push_speed > 0
        self._kick_steps = max(1, round(cfg.push_speed_time / self.dt) + 1) if self.kick_on else math.inf

    # --- the one update per step ---------------------------------------------------------------

    def update(self, obs: np.ndarray, state: np.ndarray, t: np.ndarray, legs: dict[str, np.ndarray]) -> RecoveryStep:
        """Decide the step for the action at run time ``t`` ``(n,)``: see the push, run the holds, go
        over to (or back from) the quick trot, brace the feet; writes the recovery's fields of
        ``state``. ``legs``: the step's leg odometry (``foot_velocity (n, 4, 3)``, ``tilt (n, 2)``,
        ``sway_rate (n, 2)``, as :meth:`~controllers.FootPlacementPI._legs` gives them)."""
        cfg, get, put = self.config, self._get, self._set
        tilt = legs["tilt"]
        if self.kick_on:
            put(state, "kick_steps", self._kick_streak(obs, state, t, legs))
        seen = (np.abs(tilt).max(axis=1) > cfg.push_tilt) | self._kicked(state)
        weight, quick = self._quick_weight(obs, state, t, seen)
        now = self.timing(t, weight, quick)
        widened = get(state, "widen_left") > 0  # the hold as the last step left it
        widening = np.where(widened[:, None, None], self.widening, 0.0)
        if self.holds_on:
            put(state, "widen_left", self._hold(state, "widen_left", seen, cfg.widen_hold))
            put(state, "lean_left", self._hold(state, "lean_left", seen, cfg.lean_hold))
        was_braced = get(state, "brace")
        braced = self._brace(obs, state, now, tilt) if self.brace_on else was_braced
        on_quick = weight > 0.5 if self.quick_on and weight.any() else None
        return RecoveryStep(
            now=now,
            push_seen=seen,
            lean_limit=self.lean_limit(state),
            integral_gain=self.integral_gain(state),
            widening=widening,
            braced=braced,
            released=was_braced & ~braced,
            on_quick_trot=on_quick,
        )

    # --- the PI's hooks: pure reads of this step's decision ------------------------------------

    def lean_limit(self, state: np.ndarray) -> np.ndarray:
        """The stance legs' lean limit ``(n,)`` (rad): ``lean_limit`` while its hold runs, else the
        PI's ``max_correction``."""
        return np.where(self._get(state, "lean_left") > 0, self.config.lean_limit, self.max_correction)

    def integral_gain(self, state: np.ndarray) -> np.ndarray:
        """The attitude PI's integral gain ``(n,)`` (1/s): ``ki_scale`` of its ``ki`` while the quick
        steps are wanted, else ``ki``."""
        ki = np.full(len(state), self.ki)
        if not self.softer_integral:
            return ki
        pushed = self._get(state, "quick_left") > 0
        return np.where(pushed, self.config.ki_scale * ki, ki)

    def kept_down(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The braced feet ``(n, 4)`` and where they are kept ``(n, 4, 3)`` (``None`` without the brace)."""
        if not self.brace_on:
            return None
        return self._get(state, "brace"), self._get(state, "brace_feet")

    def status(self, state: np.ndarray) -> RecoveryStatus:
        get = self._get
        return RecoveryStatus(
            odometry_push=self._kicked(state),
            lean_left=get(state, "lean_left"),
            widen_left=get(state, "widen_left"),
            quick_left=get(state, "quick_left"),
            quick_weight=get(state, "quick_weight"),
            braced=get(state, "brace"),
        )

    # --- after the PI: the release fade ---------------------------------------------------------

    def fade_release(self, state: np.ndarray, offset: np.ndarray, step: RecoveryStep) -> np.ndarray:
        """``offset (n, 4, 3)`` plus, for feet released from a brace on this step or earlier in this
        swing, the step between their last braced offset and the swing's, faded out (quintic) over
        the rest of the swing; records the offset in ``state``."""
        get, put = self._get, self._set
        progress, in_air = step.now["progress"], step.now["swing"]
        last = get(state, "last_offset")
        jump = np.where(step.released[..., None], last - offset, get(state, "release"))
        start = np.where(step.released, progress, get(state, "release_progress"))
        start = np.where(in_air, start, 1.0)
        jump = np.where(in_air[..., None], jump, 0.0)
        fade = 1.0 - _blend((progress - start) / np.maximum(1.0 - start, 1e-9))
        offset = offset + np.where((start < 1.0)[..., None], jump * fade[..., None], 0.0)
        put(state, "release", jump)
        put(state, "release_progress", start)
        put(state, "last_offset", offset)
        return offset

    # --- the parts -----------------------------------------------------------------------------

    def timing(
        self, t: np.ndarray, weight: np.ndarray, quick: dict[str, np.ndarray] | None = None
    ) -> dict[str, np.ndarray]:
        """The time-only terms of the plan at ``t``, blended towards the quick trot's (``quick``, those
        at ``t``; computed here if needed) by the quick steps' ``weight (n,)``, with ``shift``."""
        now = self._plan_at(t)
        now["shift"] = np.zeros_like(now["feet"])
        if not (self.quick_on and weight.any()):
            return now
        quick = self._terms_at(t, self.quick_planner) if quick is None else quick
        w = weight[:, None]
        mixed = {name: now[name] + w[..., None] * (quick[name] - now[name]) for name in ("feet", "give")}
        mixed["sigma"] = now["sigma"] + w * (quick["sigma"] - now["sigma"])
        over = w > 0.5
        for name in ("swing", "progress"):
            mixed[name] = np.where(over, quick[name], now[name])
        mixed["sway"] = now["sway"]
        mixed["shift"] = mixed["feet"] - now["feet"]
        return mixed

    def _quick_weight(
        self, obs: np.ndarray, state: np.ndarray, t: np.ndarray, seen: np.ndarray
    ) -> tuple[np.ndarray, dict[str, np.ndarray] | None]:
        """The quick steps' hold and weight after this step (written to ``state``): ``quick_hold`` s
        after a push seen on a straight-ahead command after the stand-up, the weight moves towards 1,
        else towards 0, by ``dt / quick_ramp`` a step, starting only where both trots have the same
        feet in the air. Also the quick trot's time-only terms at ``t`` where they were needed."""
        weight = self._get(state, "quick_weight")
        if not self.quick_on:
            return weight, None
        cfg = self.config
        # Straight ahead only: the env times the commanded sideways and turning strides to the plan.
        straight = (obs[:, OBS_SLICES["command"]][:, 1:] == 0).all(axis=1)
        pushed = seen & (t > self.stand_duration) & straight
        left = self._hold(state, "quick_left", pushed, cfg.quick_hold)
        self._set(state, "quick_left", left)
        wanted = left > 0
        if not (wanted.any() or weight.any()):
            return weight, None
        moving = (weight > 0) & (weight < 1)
        quick = self._terms_at(t, self.quick_planner)
        agree = (quick["swing"] == self._plan_at(t)["swing"]).all(axis=1)
        step = self.dt / cfg.quick_ramp
        up = wanted & (agree | moving)
        down = ~wanted & (agree | moving)
        weight = np.clip(weight + step * up - step * down, 0.0, 1.0)
        self._set(state, "quick_weight", weight)
        return weight, quick

    def _brace(self, obs: np.ndarray, state: np.ndarray, now: dict[str, np.ndarray], tilt: np.ndarray) -> np.ndarray:
        """The brace: lifting feet ``(n, 4)`` kept on the ground where the body falls towards them;
        writes them and where they are kept to ``state``."""
        cfg, get = self.config, self._get
        in_air, progress = now["swing"], now["progress"]
        sunk = tilt[:, 1:2] * self.nominal[:, 0] - tilt[:, 0:1] * self.nominal[:, 1]  # (n, 4) m, each foot's corner
        was = get(state, "brace")
        unbraced = get(state, "release_progress") >= 1.0  # not yet braced in this swing
        keep = was & in_air & (progress < cfg.brace_until) & (sunk > cfg.brace_release * cfg.brace_drop)
        start = in_air & ~was & unbraced & (progress < cfg.brace_progress) & (sunk > cfg.brace_drop)
        ground = now["feet"].copy()
        ground[..., 2] = self.nominal[:, 2] - self.gait.stance_depth  # loaded, like a stance foot
        ground[..., 1] += self._step_out
        feet = get(state, "brace_feet")
        feet = np.where(start[..., None], ground, feet)
        feet[..., :2] -= obs[:, None, OBS_SLICES["command"]][..., :2] * self.dt  # moving back as a stance foot does
        down = keep | start
        self._set(state, "brace", down)
        self._set(state, "brace_feet", np.where(down[..., None], feet, 0.0))
        return down

    def _kick_streak(
        self, obs: np.ndarray, state: np.ndarray, t: np.ndarray, legs: dict[str, np.ndarray]
    ) -> np.ndarray:
        """The odometry trigger's count ``(n,)`` of steps in a row on which every foot in contact has
        read the body more than ``push_speed`` off its planned velocity, in the first
        ``push_speed_window`` of a half period; 0 elsewhere."""
        cfg = self.config
        run_time = t - self.dt
        half = self.gait.swing_duration
        armed = (run_time > self.stand_duration) & (
            (run_time - self.stand_duration) % half < cfg.push_speed_window * half
        )
        contact = obs[:, OBS_SLICES["foot_contact"]] > 0.5
        heading = obs[:, OBS_SLICES["heading_error"]]  # (n, 1), against the feet
        measured = heading_frame(legs["foot_velocity"], legs["tilt"][:, None, :], heading)  # (n, 4, 2)
        planned = obs[:, OBS_SLICES["command"]][:, :2] + legs["sway_rate"]
        error = np.linalg.norm(planned[:, None, :] - measured, axis=-1)  # (n, 4) m/s
        least = np.where(contact, error, np.inf).min(axis=1)  # over the feet on the ground
        kicked = np.isfinite(least) & (least > cfg.push_speed) & armed
        return np.where(kicked, self._get(state, "kick_steps") + 1, 0.0)

    def _kicked(self, state: np.ndarray) -> np.ndarray:
        """``(n,)``: the odometry trigger's count has reached ``push_speed_time``."""
        return self._get(state, "kick_steps") >= self._kick_steps

    def _hold(self, state: np.ndarray, name: str, pushed: np.ndarray, hold: float) -> np.ndarray:
        """Time left ``(n,)`` (s) on hold ``name`` after this step: ``hold`` where ``pushed``, else one
        step less than before, down to 0."""
        return np.where(pushed, hold, np.maximum(self._get(state, name) - self.dt, 0.0))

    def _get(self, state: np.ndarray, name: str) -> np.ndarray:
        return self.state_layout.get(state, name)

    def _set(self, state: np.ndarray, name: str, value: np.ndarray) -> None:
        self.state_layout.set(state, name, value)
