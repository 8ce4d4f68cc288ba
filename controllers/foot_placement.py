"""Foot placement on top of the PI reference: the third step of the classical ladder.

:class:`FootPlacementPI` is :class:`~controllers.pi_attitude.PIAttitudeController` (attitude loop,
sway, catch, heading loop; only the stance legs' lean limit and the integral gain are lower just
after a push, 5) plus
velocity feedback through the feet, a slope estimate and a brace against pushes, using only what a
real robot measures: the IMU (gravity direction, gyro), joint encoders, foot contacts and the
command in the observation. It never reads the simulator's base state.

1. **Leg odometry** (:mod:`controllers.odometry`): the base velocity from the stance legs,
   ``v = -mean(J(q)·q̇ + ω × p)``, levelled by the IMU and turned onto the commanded heading,
   low-passed with time constant ``velocity_filter``. The error is taken against the *planned*
   body velocity, the command plus the sway plan's own weave, so the deliberate ±3 cm sway is not
   read as a tracking error. It is faded in over the first ``ramp_periods`` gait periods of the
   trot, while the body speeds up from standing to the command (an error the loop must not chase).
   The controller itself speeds up gently: its stride starts at zero and blends up to the command
   over ``|v_cmd| / max_accel`` s (1 s to 1 m/s; a full-speed stride from standing made the 1 m/s
   trot stumble, while a 1 s ramp at the paper's 0.1 m/s tipped its turns).
2. **Stride correction** (speed tracking): stance feet sweep at the command plus
   ``Δv = kp·e + ∫ki·e dt`` (``e`` = planned minus measured velocity, clipped to
   ``max_stride_correction``), as the linear stride ``σ·Δv·(Ts + τ)``
   (:func:`~quadtrot_env.gait.linear_stride`), each leg's ``Δv`` latched at its touch-down (a
   stance foot's sweep is not changed under it) and blended in over its swing. A foot that slips, or a slope that takes away
   progress, is made up by sweeping faster. The gains are ``stride_kp``, ``stride_ki`` for periods
   up to ``gain_period`` (0.6 s) and shrink as ``(gain_period/T0)²`` for slower trots: at the
   paper's 2 s trot the stance-leg estimate swings with the ±3 cm sway and the full gains tilt the
   body 1° RMS, five times the PI's own.
3. **Raibert placement** (balance): Raibert's landing point is ``(Ts + τ)/2·v + k·(v̂ - v_cmd)``.
   The plan already lands each foot at stance time × command / 2 (its stride); the controller
   moves that landing by ``k·(v̂ - v_plan)`` (``raibert_gain``), clipped to ``max_placement``
   (and, on slow trots, by the stance widening of 5), blended in over the swing and held through the stance (a foot on the ground stays where it
   landed). A push that speeds the body up makes the next feet land further out and catch it,
   sideways too. (Using the measured velocity in the stance-time term as well, a gain of
   ``(Ts + τ)/2 + k``, tipped the 1 m/s trot over in probe runs: on a position-controlled trot the
   stride, not the landing point, sets the speed.)

4. **Terrain** (``terrain``): the ground's slope from the feet on it (:mod:`controllers.terrain`,
   a least-squares plane through the stance feet, levelled by the IMU, forgetting over
   ``terrain_filter`` s; less a deadband of ``terrain_deadband``, a 2 % grade, 1.1°, so that flat
   ground reads flat), and every planned foot height sheared onto it, ``Δz = s·(x, y)``. The
   body stays level with its feet under its hips, uphill and down: without it a 10° slope
   saturates the foot offsets (the leg-vector method levels the body by turning the legs about
   the base, leaving the support 8.7 cm uphill of the centre of mass) and every policy falls.
5. **Push recovery** (slow trots, the paper's 2 s one; ``benchmarks/tune_push.py``). Under the
   ladder's 600 N × 0.1 s pushes the falls come mostly from pushes in the hand-over or the early
   swing, towards the side of a foot that is lifting: the body tips about the support diagonal onto
   a leg that is rising away from the ground. Five changes, and two ways to see a push:

   * **Brace** (``brace_drop``): a foot in the first ``brace_progress`` of its airborne time whose
     corner of the body has sunk by more than ``brace_drop`` (from the IMU: ``pitch·x - roll·y``
     at the nominal foot; 1.2 cm is 2-3° of tilt, which the undisturbed trot does not reach) is
     kept on the ground, loaded like a stance foot, moving back as one, and compensated as a stance
     leg by the PI (:meth:`~controllers.pi_attitude.PIAttitudeController._kept_down`), so that it
     pushes its corner back up instead of leaving. It lets go once the sink is below ``brace_release`` of the
     threshold or at ``brace_until`` of the airborne time, and then swings the rest of the way (the
     offset's step at the release fades out over the remaining swing). Only on trots of period
     ``recovery_min_period`` (1 s) or more: a fast trot's swing is over before the body can fall, and
     in probe runs bracing there broke the 1 m/s trot's speed tracking. ``brace_step_out`` (m; 0,
     off, by default) sets the braced foot down that far further out to the side than where it
     lifted, widening the edge the body would roll over (a fall traced one by one, seed 20002:
     pushed to the right as RF lifted, the robot rolled onto its two right feet with RF braced
     where it stood). At 0.08 it sheds a few falls, too few to tell from chance, and costs the
     milder disturbances their attitude (below), so it stays off.
   * **Lean limit after a push**: for ``push_hold`` (0.6 s) after the IMU tilt last passed
     ``push_tilt`` (0.07 rad, 4°; of the undisturbed trots only the 1 m/s one gets there, in its
     first second while it speeds up from standing), the PI underneath clips
     the stance legs' lean at ``pushed_lean_limit`` (:data:`PUSHED_LEAN_LIMIT`, 0.10 rad) instead of
     its own 0.17 (:meth:`~controllers.pi_attitude.PIAttitudeController._lean_limit`). The full
     lean, saturating the 8 cm offsets, rocked the robot in the seconds after a push until it fell.
     A lower limit held all the time sheds fewer falls and costs the undisturbed trots their
     attitude, because the lean is also how the roll loop moves the body over its support (0.10 rad
     throughout: 13 / 14 falls, and the 0.1 m/s command's RMS tilt 2.6° against its 2° floor).
   * **Stance widening** (``stance_widening_x``, ``stance_widening_y``; :data:`STANCE_WIDENING`):
     for ``widen_hold`` (4 s) after the IMU tilt last passed ``push_tilt``, every foot lands 5 cm
     further ahead of (front) or behind (hind) and 7 cm further out to the side than the plan's
     stance, through the placement (item 3: blended in over its next swing, held through its
     stances, and back the same way when the hold runs out), on the same slow trots as the brace.
     A pushed robot that has both feet of one side, or both front feet, on the ground tips over
     that edge once the push's kinetic energy outweighs the lift of its centre of mass over the
     edge, ``m·g·(√(d² + h²) − h)`` for an edge ``d`` out at height ``h`` (:func:`tip_over_lift`):
     most of the falls the first two changes left were such slow roll-overs, 0.4-0.9 s after the
     push, the body rising as it turned over the edge. Not all the time: always on, the splayed
     feet dragged through the start of their swings and the undisturbed trot lost its trot floors
     (contact duty up to 0.79, diagonal pairs together 73-79 %; probe runs), and on fast trots it
     cost the commands their tracking (0.6 m/s with a 0.6 rad/s turn drifted 6 cm/s sideways, the
     10° climb fell to 69 % of its progress). The widening takes its share of the ±8 cm offsets: a
     foot 7 cm out has 1 cm left outwards (and 15 inwards) for the lean and the placement.
   * **Quick steps** (``quick_steps``, ``quick_hold``, ``quick_ramp``): for ``quick_hold`` (4 s, as
     long as the widening) after the IMU tilt last passed ``push_tilt``, the controller steps
     ``quick_steps`` (:data:`QUICK_STEPS`, 5) times as fast at the same speed: it follows the trot
     of period ``T0/k`` and step length ``s/k`` instead of the plan's, through the offsets (a foot
     the plan has on the ground is lifted, a swing foot set down early: at most the step height plus
     the stance depth, 6.2 cm of the ±8 cm, at the paper's gait). At the paper's 2 s trot that is a
     0.4 s trot, each half period 0.1 s in the air and the plan's 0.1 s of hand-over. An odd ``k``
     keeps the two trots in phase at every switch of the pairs (``k`` half periods of the quick trot
     fit in one of the plan's, the last on the same pair), so the controller goes over to it, and
     back, where both have the same feet in
     the air, blending over ``quick_ramp`` (0.1 s). Everything downstream follows the quick trot
     meanwhile: the PI's stance and swing legs, the stance feet of the odometry, the placement's
     swings and the brace. Only on straight-ahead commands: the env adds the commanded sideways and
     turning strides timed to the plan's stride, which the quick trot would cross (in a probe run of
     the robustness table's 0.3 rad/s turn the heading drifted 19° with them on, against 1.6°).
     The stride correction keeps the plan's stance time meanwhile, so its gain is ``k`` times as
     high while the quick trot runs. Why: on the plan's 2 s trot a diagonal pair stands alone for
     0.9 s and a swing foot comes down to catch the body once a second. Without the quick steps and
     at the paper's 0.1 m/s, FootPlacementPI falls on 19 of 960 robots at the 2 s period, 4 at 1 s,
     1 at 0.6 s (``benchmarks/push_falls.py --cadence``; the PI 236, 45, 10). Only on slow trots,
     with the brace and the widening; the fast trots step quick already.
   * **Softer integral with the quick steps** (``pushed_ki_scale``): while the quick steps are
     wanted (``quick_hold`` s after the IMU tilt last passed ``push_tilt``, straight-ahead commands,
     after the stand-up), the attitude PI underneath integrates at ``pushed_ki_scale``
     (:data:`PUSHED_KI_SCALE`, 0.25) of its gain, 10 /s instead of 40
     (:meth:`~controllers.pi_attitude.PIAttitudeController._integral_gain`). The reference's loop is
     integral-dominated (``ki`` 40 /s against ``kp`` 1), so its output lags the tilt; with the quick
     trot's touch-downs three times as often (it came with the three-fold quick steps), pushed
     robots went on rocking, by 10-20° with all four feet off the ground at times, until the
     rocking or the next push tipped them over (seed 20908, ``benchmarks/push_falls.py --trace 20908
     --start 6.3`` with ``pushed_ki_scale=1``: between two
     pushes the roll swings from +10° to −20° at the quick trot's period). On ``tune_push.py``'s 480 fresh
     robots the share of the time tilted past 10° goes from 2.0 % to 1.4 %, with no foot down from
     1.2 % to 0.5 %. The same gain all
     the time costs the undisturbed 0.1 m/s trot its attitude (worst RMS tilt 1.70° against 0.76°,
     ``tune_push.py``). Tied to the widening's hold
     instead, which also starts under a turn and, tilted past ``push_tilt`` from the stand-up on, on
     a slope, it doubled the mean max roll of the robustness table's 0.3 rad/s turn and 5° slope
     (probe run); hence only with the quick steps, and off with them (``quick_steps=1``).
   * **Seeing a push**: from the IMU, once its tilt passes ``push_tilt``; and from the leg odometry
     (``push_speed``, :data:`PUSH_SPEED`, 0.45 m/s), once every foot on the ground has read the body
     more than ``push_speed`` off its planned velocity (the command plus the sway's weave) for
     ``push_speed_time`` (0.02 s, three steps in a row at 100 Hz) within the first
     ``push_speed_window`` (55 %) of a half period after a switch of the pairs, on the slow
     trots that get the quick steps (off with them; under a turn it starts the lower lean limit and
     the widening, not the quick steps, which are for straight-ahead commands). Each foot's own estimate
     (:func:`~controllers.odometry.foot_velocities`), not their mean: a foot that lands or slips
     reads a speed of its own, a push moves the body over all of them. The tilt comes late: a
     push at the first switch of the pairs tipped the body past 4° only 0.3 s after it began (seed
     20740, ``push_falls.py --trace 20740 --start 2 --config '{"push_speed": 0}'``), too late for the
     rest to start; the odometry sees it 0.08 s after it began, before it is over, and the robot
     stays up. Why the window: late in the swing, where the swing feet come down, the body rocks on
     its feet and every foot reads large errors at once. The threshold and the window were set on
     the undisturbed trots of seeds 20000-20239 and 22000-22239 and the pushes of
     ``push_falls.py``'s seeds. What it costs where no push comes
     (``benchmarks/push_falls.py --false-alarms``, 50 undisturbed robots a case): it never fires on
     the paper's trot, with the payload, on rough ground or at 0 and 0.2 m/s (armed all through the
     half period it fires on 3, 23 and 5 of 50 of the first three); it fires on every robot on low
     friction (the feet slip), on 16 of 50 with the noisy IMU and 23 of 50 under domain
     randomisation, where the push recovery then starts on robots that were not pushed. No robot
     falls from it, but on low friction the quick steps that follow break the robustness table's
     trot floors (0 of 20 episodes trot against 13).

   Falls of 160 robots on tuning seeds 5000-5159 / 6000-6159 / unseen seeds 7000-7159, and the
   worst RMS tilt of the undisturbed 0.1 m/s command (``benchmarks/results/tune_push.md``, which
   also has the variants not listed here): the PI's own limits without the brace or the
   widening, 43 / 35 / 38 (0.79°); the brace and the lower limit after a push, 5 / 10 / 3 (0.76°);
   the widening alone, 22 / 20 / 28; the brace, the limit and the widening, 2 / 2 / 0 (0.76°);
   with the quick steps as well (three-fold), 3 / 1 / 2 (0.76°); with the softer integral too,
   1 / 1 / 1 (0.76°); with the odometry trigger too, 1 / 0 / 1 (0.76°); **with five-fold quick
   steps, 0 / 0 / 0 (0.76°)**. On 480 fresh robots (seeds 12000-12479) no fall, against 1 with
   three-fold quick steps, 1 before the trigger, 2 before the softer integral, 8 before the quick
   steps and 27 before the widening; on 960 more (``benchmarks/push_falls.py --first-seed 30000``)
   0 against 0, 5, 9 and 19; on 960 run once, after the change (``--first-seed 50000``), 0; and on
   the 960 the quick steps, the softer integral, the trigger and the five-fold cadence were tried on
   first (``push_falls.py``, seeds 20000-20959) 0 against 2, 6, 7 and 19. The brace's
   step-out, ``brace_step_out``, measured before the quick steps: 21 falls in 1,920 robots it was
   not tried on first against 31, within the noise, at a cost in attitude under the milder
   disturbances (``benchmarks/results/robustness_step_out.md``): a braced foot 8 cm out is a
   disturbance of its own where the brace acts on a small tilt; it stays off.

   Why five-fold: with three, 3 falls were left in the 1,920 robots the trigger was not tried on,
   all over the side (the body rolled onto the feet of one side while the quick trot lifted one of
   them, ``push_falls.py --trace 7018 --start 2.6 --config '{"quick_steps": 3}'``); five-fold a
   lifted foot is down again 0.1 s later. Seven-fold (a 0.29 s trot, 0.04 s in the air) gives 2
   falls on ``push_falls.py``'s 960 (``benchmarks/results/push_falls_quick7.md``), and keeping the
   feet down longer instead (the brace through the whole swing: 14) or a doubled Raibert gain (2)
   fall no less often than three-fold.

Everything is in the same action space as the PI: foot offsets of at most ``max_foot_offset`` per
axis (0.08 m), clipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import gymnasium as gym
import numpy as np

from controllers import terrain
from controllers.common import check_fields
from controllers.odometry import contact_mean, foot_velocities, heading_frame
from controllers.pi_attitude import STATE, STATE_SIZE, PIAttitudeController, PIConfig, _blend
from quadtrot_env import constants as C
from quadtrot_env.gait import TrotGait
from quadtrot_env.layout import slices
from quadtrot_env.observation import OBS_SLICES
from quadtrot_env.rotations import gravity_to_roll_pitch

PLACEMENT_FIELDS: dict[str, int] = {
    "velocity": 2,  # filtered leg-odometry velocity along the commanded heading (m/s)
    "stride_integral": 2,  # integral term of the stride correction (m/s)
    "stride_hold": 2 * C.N_LEGS,  # per leg: the stride correction it landed with, held in stance (m/s)
    "placement": 2 * C.N_LEGS,  # per leg: the placement offset of the last step (m, x y)
    "hold": 2 * C.N_LEGS,  # per leg: the placement it landed with, held in stance (m)
    "terrain": terrain.STATE_SIZE,  # running plane fit of the stance feet (m²)
    "brace": C.N_LEGS,  # per leg: 1 while a lifting foot is kept on the ground
    "brace_feet": 3 * C.N_LEGS,  # per leg: where it is kept (m, {B}, planned feet less the sway)
    "release": 3 * C.N_LEGS,  # per leg: the offset's step at its release, faded out over the swing (m)
    "release_progress": C.N_LEGS,  # per leg: airborne progress at its release (1: not braced this swing)
    "offset": 3 * C.N_LEGS,  # per leg: the last step's offset (m)
    "pushed": 1,  # time left (s) on the lower lean limit after the IMU tilt last passed ``push_tilt``
    "widened": 1,  # time left (s) on the wider stance after the IMU tilt last passed ``push_tilt``
    "quick": 1,  # time left (s) on the quick steps after the IMU tilt last passed ``push_tilt``
    "quick_weight": 1,  # how far (0-1) the plan has gone over to the quick steps
    "kick": 1,  # steps in a row every foot on the ground has read the body ``push_speed`` off its plan
}
"""Columns this controller appends to the PI's state, by name."""
PUSH_SPEED = 0.45
"""Leg-odometry error (m/s) every foot on the ground must read to mark a push: see the module doc, 5."""
PUSHED_KI_SCALE = 0.25
"""The share of the attitude PI's integral gain left just after a push: see the module doc, 5."""
PUSHED_LEAN_LIMIT = 0.10
"""The stance legs' lean limit (rad) just after a push (the PI's own ``max_correction`` is 0.17):
see the module doc, 5."""
QUICK_STEPS = 5
"""How many times as fast a slow trot steps for a while after a push (odd: see the module doc, 5)."""
STANCE_WIDENING = (0.05, 0.07)
"""How far (m) every foot lands outside the plan's stance, along x and y: see the module doc, 5."""
PLACEMENT = {name: slice(s.start + STATE_SIZE, s.stop + STATE_SIZE) for name, s in slices(PLACEMENT_FIELDS).items()}


@dataclass(frozen=True)
class FootPlacementConfig:
    """Gains of :class:`FootPlacementPI` (velocities in m/s, times in s, lengths in m).

    ``pi`` is the attitude controller underneath (the reference's defaults). ``brace_drop`` (m; 0
    switches the brace off), ``brace_release`` (fraction of it), ``brace_progress`` and
    ``brace_until`` (fractions of the airborne time), ``brace_step_out`` (m, sideways outward: where
    a braced foot is set down, from where it lifted; 0 keeps it there): the brace; ``stance_widening_x``,
    ``stance_widening_y`` (m, outward), ``widen_hold`` (s): the stance widening after a push;
    ``recovery_min_period`` (s): the shortest gait period that gets the brace, the widening and the
    quick steps; ``pushed_lean_limit`` (rad, at most ``pi.max_correction``, which switches it off),
    ``push_tilt`` (rad), ``push_hold`` (s): the lean limit after a push; ``quick_steps`` (an odd
    whole number, times the cadence; 1 switches them off), ``quick_hold`` (s), ``quick_ramp`` (s,
    > 0): the quick steps after a push; ``pushed_ki_scale`` (in [0, 1]; 1 switches it off): the
    share of ``pi.ki`` left while the quick steps are wanted; ``push_speed`` (m/s; 0 switches it
    off), ``push_speed_time`` (s), ``push_speed_window`` (in [0, 1], of the half period): the leg
    odometry's push trigger (module doc, 5)."""

    pi: PIConfig = field(default_factory=PIConfig)
    velocity_filter: float = 0.15
    stride_kp: float = 0.2
    stride_ki: float = 1.0
    gain_period: float = 0.6
    max_stride_correction: float = 0.3
    raibert_gain: float = 0.05
    max_placement: float = 0.03
    ramp_periods: float = 1.0
    max_accel: float = 1.0
    terrain: bool = True
    terrain_filter: float = 0.5
    terrain_deadband: float = 0.02
    stance_widening_x: float = STANCE_WIDENING[0]
    stance_widening_y: float = STANCE_WIDENING[1]
    brace_drop: float = 0.012
    brace_release: float = 0.5
    brace_progress: float = 0.3
    brace_until: float = 0.5
    brace_step_out: float = 0.0
    recovery_min_period: float = 1.0
    pushed_lean_limit: float = PUSHED_LEAN_LIMIT
    pushed_ki_scale: float = PUSHED_KI_SCALE
    push_tilt: float = 0.07
    push_speed: float = PUSH_SPEED
    push_speed_time: float = 0.02
    push_speed_window: float = 0.55
    push_hold: float = 0.6
    widen_hold: float = 4.0
    quick_steps: int = QUICK_STEPS
    quick_hold: float = 4.0
    quick_ramp: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.pi, PIConfig):
            raise TypeError(f"FootPlacementConfig.pi must be a PIConfig; got {type(self.pi).__name__}")
        check_fields(self, skip=("pi",))
        for name in ("velocity_filter", "terrain_filter"):
            if getattr(self, name) == 0:
                raise ValueError(f"FootPlacementConfig.{name} must be > 0 s")
        for name in ("brace_release", "brace_progress", "brace_until", "pushed_ki_scale", "push_speed_window"):
            if getattr(self, name) > 1:
                raise ValueError(f"FootPlacementConfig.{name} must be in [0, 1]; got {getattr(self, name)!r}")
        if not isinstance(self.quick_steps, int) or self.quick_steps % 2 == 0:
            raise ValueError(
                f"FootPlacementConfig.quick_steps must be an odd whole number >= 1 (1: off); got {self.quick_steps!r}"
            )
        if self.quick_ramp == 0:
            raise ValueError("FootPlacementConfig.quick_ramp must be > 0 s")
        if self.pushed_lean_limit > self.pi.max_correction:
            raise ValueError(
                f"FootPlacementConfig.pushed_lean_limit must be in [0, pi.max_correction = "
                f"{self.pi.max_correction}]; got {self.pushed_lean_limit!r}"
            )


def tip_over_lift(edge: float, height: float) -> float:
    """How far (m) the centre of mass rises as the body turns over a support edge ``edge`` m out
    from under it at ``height`` m: the energy a push must bring to tip it, per unit weight."""
    return math.hypot(edge, height) - height


class FootPlacementPI(PIAttitudeController):
    """The PI reference plus leg-odometry velocity feedback through stride and foot placement, and
    foot heights that follow the slope felt by the stance feet.

    Args:
        env: as for :class:`~controllers.pi_attitude.PIAttitudeController`.
        config: gains (:class:`FootPlacementConfig`).

    ``predict`` follows SB3 like the PI's; the state has the PI's columns (:data:`STATE`) then
    :data:`PLACEMENT`.
    """

    state_size = STATE_SIZE + sum(PLACEMENT_FIELDS.values())

    def __init__(self, env: gym.Env, config: FootPlacementConfig | None = None) -> None:
        self.placement_config = config or FootPlacementConfig()
        super().__init__(env, self.placement_config.pi)
        self.kinematics = env.unwrapped.kinematics
        self.stance_duration_s = float(self.gait.stance_duration)
        # Gentler on slow trots, whose stance-leg estimate swings with the sway (see the module doc).
        cfg = self.placement_config
        scale = min(1.0, cfg.gain_period / self.gait.period) ** 2
        self._stride_kp, self._stride_ki = cfg.stride_kp * scale, cfg.stride_ki * scale
        slow = self.gait.period >= cfg.recovery_min_period  # push recovery: module doc, 5
        self._bracing = cfg.brace_drop > 0 and slow
        for name in ("stance_widening_x", "stance_widening_y", "brace_step_out"):
            if getattr(cfg, name) > self.max_offset:
                raise ValueError(
                    f"FootPlacementConfig.{name} must be in [0, max_foot_offset = {self.max_offset}] m; "
                    f"got {getattr(cfg, name)!r}"
                )
        outward = np.sign(self.nominal[:, :2])  # (4, 2): +1 where a foot stands ahead of / left of the base
        self._widening = outward * np.array([cfg.stance_widening_x, cfg.stance_widening_y]) * slow
        self._step_out = outward[:, 1] * cfg.brace_step_out  # (4,) m along y
        # The quick steps' trot: k times the cadence at the same speed, in phase at every switch.
        k = cfg.quick_steps
        self._quick = slow and k > 1
        quick_gait = replace(self.gait, period=self.gait.period / k, step_length=self.gait.step_length / k)
        self._quick_planner = replace(self.planner, gait=quick_gait)
        self._softer_integral = self._quick and cfg.pushed_ki_scale < 1
        self._kicking = self._quick and cfg.push_speed > 0
        self._kick_steps = max(1, round(cfg.push_speed_time / self.dt) + 1) if self._kicking else math.inf

    def _offsets(self, obs: np.ndarray, state: np.ndarray) -> np.ndarray:
        t = state[:, STATE["time"]][:, 0] + self.dt  # the step the action is for
        was_in_air = state[:, STATE["in_air"]] > 0.5
        legs = {**self._legs(obs), "sway_rate": self._sway_rate(t - self.dt)}  # the plan's weave, m/s
        self._update_kick(obs, state, t, legs)
        now = self._now(t, state, self._update_quick(obs, state, t, legs["tilt"]))
        extra = self._placement_offsets(obs, state, t, was_in_air, now, legs)
        was_braced = state[:, PLACEMENT["brace"]] > 0.5
        offset = super()._offsets(obs, state, now)  # calls _kept_down, which updates the brace
        braced = state[:, PLACEMENT["brace"]] > 0.5
        extra[..., :2] = np.where(braced[..., None], 0.0, extra[..., :2])  # a braced foot stays where it is
        offset = self._fade_release(state, offset + extra, was_braced & ~braced, now)
        return offset + now["shift"]  # the quick trot's feet against the env's plan (0 off it)

    def _update_quick(
        self, obs: np.ndarray, state: np.ndarray, t: np.ndarray, tilt: np.ndarray
    ) -> dict[str, np.ndarray] | None:
        """The quick steps (module doc, 5): ``quick_hold`` s after a push was last seen
        (:meth:`_push_seen`; ``tilt``: the IMU's roll and pitch ``(n, 2)``) the plan goes over to the
        quick trot, and then back, each over ``quick_ramp`` s, starting only where both trots have
        the same feet in the air; updates ``state``. Returns the
        quick trot's time-only terms at ``t`` where it needed them (any robot on or going over),
        else ``None``."""
        if not self._quick:
            return None
        cfg = self.placement_config
        # Straight ahead only: the env times the commanded sideways and turning strides to the plan.
        straight = (obs[:, OBS_SLICES["command"]][:, 1:] == 0).all(axis=1)
        pushed = self._push_seen(state, tilt) & (t > self.stand_duration) & straight
        wanted = self._hold_after_push(state, "quick", pushed, cfg.quick_hold) > 0
        weight = state[:, PLACEMENT["quick_weight"]][:, 0]
        if not (wanted.any() or weight.any()):
            return None
        moving = (weight > 0) & (weight < 1)
        quick = self._time_terms(t, self._quick_planner)
        agree = (quick["swing"] == self._at(t)["swing"]).all(axis=1)
        step = self.dt / cfg.quick_ramp
        up = wanted & (agree | moving)
        down = ~wanted & (agree | moving)
        weight = np.clip(weight + step * up - step * down, 0.0, 1.0)
        state[:, PLACEMENT["quick_weight"]] = weight[:, None]
        return quick

    def _now(
        self, t: np.ndarray, state: np.ndarray, quick: dict[str, np.ndarray] | None = None
    ) -> dict[str, np.ndarray]:
        """The time-only terms of the env's plan, blended towards the quick trot's (``quick``, those
        at ``t``; computed here if not given) by the quick steps' weight, and ``shift (n, 4, 3)``:
        the blended feet less the plan's (m, {B})."""
        now = self._at(t)
        weight = state[:, PLACEMENT["quick_weight"]][:, 0]
        now["shift"] = np.zeros_like(now["feet"])
        if not (self._quick and weight.any()):
            return now
        quick = self._time_terms(t, self._quick_planner) if quick is None else quick
        w = weight[:, None]
        mixed = {name: now[name] + w[..., None] * (quick[name] - now[name]) for name in ("feet", "give")}
        mixed["sigma"] = now["sigma"] + w * (quick["sigma"] - now["sigma"])
        over = w > 0.5
        for name in ("swing", "progress"):
            mixed[name] = np.where(over, quick[name], now[name])
        mixed["sway"] = now["sway"]
        mixed["shift"] = mixed["feet"] - now["feet"]
        return mixed

    def _integral_gain(self, state: np.ndarray) -> np.ndarray:
        """The attitude PI's integral gain ``(n,)`` (1/s): ``pushed_ki_scale`` of its ``ki`` while the
        quick steps are wanted after a push (module doc, 5; their hold as :meth:`_update_quick` left
        it this step), else ``ki``."""
        ki = super()._integral_gain(state)
        if not self._softer_integral:
            return ki
        pushed = state[:, PLACEMENT["quick"]][:, 0] > 0
        return np.where(pushed, self.placement_config.pushed_ki_scale * ki, ki)

    def _lean_limit(self, state: np.ndarray, tilt: np.ndarray) -> np.ndarray:
        """The stance legs' lean limit ``(n,)`` (rad): ``pushed_lean_limit`` for ``push_hold`` s after
        a push was last seen (:meth:`_push_seen`, from the IMU tilt ``(n, 2)`` or the odometry; module
        doc, 5), else the PI's own. It also restarts the stance widening's ``widen_hold`` (read by
        :meth:`_placement` next step); updates ``state``."""
        cfg = self.placement_config
        pushed = self._push_seen(state, tilt)
        self._hold_after_push(state, "widened", pushed, cfg.widen_hold)
        left = self._hold_after_push(state, "pushed", pushed, cfg.push_hold)
        return np.where(left > 0, cfg.pushed_lean_limit, cfg.pi.max_correction)

    def _push_seen(self, state: np.ndarray, tilt: np.ndarray) -> np.ndarray:
        """Robots ``(n,)`` a push is seen on this step (module doc, 5): the IMU tilt ``(n, 2)`` past
        ``push_tilt``, or the leg odometry's kick (:meth:`_update_kick`, already run this step)."""
        return (np.abs(tilt).max(axis=1) > self.placement_config.push_tilt) | self._kicked(state)

    def _kicked(self, state: np.ndarray) -> np.ndarray:
        """Robots ``(n,)`` on which the leg odometry's push trigger fires this step (its count of
        steps in a row, :meth:`_update_kick`, has reached ``push_speed_time``)."""
        return state[:, PLACEMENT["kick"]][:, 0] >= self._kick_steps

    def _update_kick(self, obs: np.ndarray, state: np.ndarray, t: np.ndarray, legs: dict[str, np.ndarray]) -> None:
        """Counts in ``state`` the steps in a row on which every foot in contact has read the body
        more than ``push_speed`` off its planned velocity (module doc, 5), in the first
        ``push_speed_window`` of each half period of a slow trot; 0 elsewhere."""
        cfg = self.placement_config
        if not self._kicking:
            return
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
        streak = state[:, PLACEMENT["kick"]][:, 0]
        state[:, PLACEMENT["kick"]] = np.where(kicked, streak + 1, 0.0)[:, None]

    def _hold_after_push(self, state: np.ndarray, column: str, pushed: np.ndarray, hold: float) -> np.ndarray:
        """Time left ``(n,)`` (s) in the :data:`PLACEMENT` ``column``: ``hold`` where ``pushed (n,)``,
        else one step less than before, down to 0; written back to ``state``."""
        left = np.where(pushed, hold, np.maximum(state[:, PLACEMENT[column]][:, 0] - self.dt, 0.0))
        state[:, PLACEMENT[column]] = left[:, None]
        return left

    def _kept_down(
        self, obs: np.ndarray, state: np.ndarray, now: dict[str, np.ndarray], tilt: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The brace (module doc, 5): lifting feet ``(n, 4)`` kept on the ground where the body
        falls towards them, and where ``(n, 4, 3)``; updates ``state``."""
        cfg, n = self.placement_config, len(obs)
        if not self._bracing:
            return None
        in_air, progress = now["swing"], now["progress"]
        sunk = tilt[:, 1:2] * self.nominal[:, 0] - tilt[:, 0:1] * self.nominal[:, 1]  # (n, 4) m, each foot's corner
        was = state[:, PLACEMENT["brace"]] > 0.5
        unbraced = state[:, PLACEMENT["release_progress"]] >= 1.0  # not yet braced in this swing
        keep = was & in_air & (progress < cfg.brace_until) & (sunk > cfg.brace_release * cfg.brace_drop)
        start = in_air & ~was & unbraced & (progress < cfg.brace_progress) & (sunk > cfg.brace_drop)
        ground = now["feet"].copy()
        ground[..., 2] = self.nominal[:, 2] - self.gait.stance_depth  # loaded, like a stance foot
        ground[..., 1] += self._step_out
        feet = state[:, PLACEMENT["brace_feet"]].reshape(n, C.N_LEGS, 3)
        feet = np.where(start[..., None], ground, feet)
        feet[..., :2] -= obs[:, None, OBS_SLICES["command"]][..., :2] * self.dt  # moving back as a stance foot does
        down = keep | start
        state[:, PLACEMENT["brace"]] = down
        state[:, PLACEMENT["brace_feet"]] = np.where(down[..., None], feet, 0.0).reshape(n, -1)
        return down, feet

    def _fade_release(
        self, state: np.ndarray, offset: np.ndarray, released: np.ndarray, now: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``offset (n, 4, 3)`` plus, for feet ``released`` from a brace this step or earlier in
        this swing, the step between their last braced offset and the swing's, faded out (quintic)
        over the rest of the swing; updates ``state``."""
        n = len(offset)
        progress, in_air = now["progress"], now["swing"]
        last = state[:, PLACEMENT["offset"]].reshape(n, C.N_LEGS, 3)
        step = np.where(released[..., None], last - offset, state[:, PLACEMENT["release"]].reshape(n, C.N_LEGS, 3))
        start = np.where(released, progress, state[:, PLACEMENT["release_progress"]])
        start = np.where(in_air, start, 1.0)
        step = np.where(in_air[..., None], step, 0.0)
        fade = 1.0 - _blend((progress - start) / np.maximum(1.0 - start, 1e-9))
        offset = offset + np.where((start < 1.0)[..., None], step * fade[..., None], 0.0)
        state[:, PLACEMENT["release"]] = step.reshape(n, -1)
        state[:, PLACEMENT["release_progress"]] = start
        state[:, PLACEMENT["offset"]] = offset.reshape(n, -1)
        return offset

    def _placement_offsets(
        self,
        obs: np.ndarray,
        state: np.ndarray,
        t: np.ndarray,
        was_in_air: np.ndarray,
        now: dict[str, np.ndarray],
        legs: dict[str, np.ndarray],
    ) -> np.ndarray:
        """Stride correction plus Raibert placement, ``(n, 4, 3)``, with ``now`` this step's time-only
        terms (:meth:`_at`) and ``legs`` its :meth:`_legs` and planned sway velocity; updates ``state``."""
        cfg = self.placement_config
        trot_time = t - self.dt - self.stand_duration
        trotting = trot_time >= 0
        ramp = _blend(trot_time / max(cfg.ramp_periods * self.gait.period, 1e-9))[:, None]
        command = obs[:, OBS_SLICES["command"]][:, :2]
        accel_time = np.maximum(np.linalg.norm(command, axis=-1) / max(cfg.max_accel, 1e-9), 1e-9)
        accel = _blend(trot_time / accel_time)[:, None]
        legs = {**legs, "contact": self._feet_down(obs, t, state)}
        error = ramp * self._velocity_error(obs, state, accel * command, trotting, legs)  # (n, 2), planned - measured
        integral = state[:, PLACEMENT["stride_integral"]] + self._stride_ki * error * self.dt
        limit = cfg.max_stride_correction
        integral = np.where(trotting[:, None], np.clip(integral, -limit, limit), 0.0)
        state[:, PLACEMENT["stride_integral"]] = integral
        correction = np.clip(self._stride_kp * error + integral, -limit, limit)
        per_leg = (
            self._latched(state, correction, now["swing"], now["progress"], was_in_air)
            - (1.0 - accel)[..., None] * command[:, None, :]
        )
        offset = np.zeros((len(obs), C.N_LEGS, 3))
        offset[..., :2] = now["sigma"][..., None] * per_leg * self.stance_duration_s  # σ·Δv·(Ts + τ) per leg
        offset[..., :2] += self._placement(state, -error, now["swing"], now["progress"], was_in_air, trotting)
        if cfg.terrain:
            offset[..., 2] += self._terrain_shear(state, now["feet"], legs)
        return offset

    def _legs(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """What this step's odometry, push trigger and slope estimate read, computed once: joint
        angles ``q (n, 4, 3)``, the feet by forward kinematics ``(n, 4, 3)`` (m, {B}), the IMU's
        roll and pitch ``(n, 2)`` and each foot's odometry (:func:`~controllers.odometry.foot_velocities`,
        ``(n, 4, 3)``, m/s, {B})."""
        n = len(obs)
        q = obs[:, OBS_SLICES["joint_pos"]].reshape(n, C.N_LEGS, 3)
        qd = obs[:, OBS_SLICES["joint_vel"]].reshape(n, C.N_LEGS, 3)
        feet = self.kinematics.foot_positions(q)
        gyro, gravity = obs[:, OBS_SLICES["gyro"]], obs[:, OBS_SLICES["gravity"]]
        return {
            "q": q,
            "feet": feet,
            "tilt": gravity_to_roll_pitch(gravity),
            "foot_velocity": foot_velocities(self.kinematics, q, qd, gyro, gravity, feet=feet),
        }

    def _terrain_shear(self, state: np.ndarray, feet: np.ndarray, legs: dict[str, np.ndarray]) -> np.ndarray:
        """Planned ``feet`` heights moved onto the estimated ground plane, ``(n, 4)`` (m); updates the fit."""
        alpha = self.dt / self.placement_config.terrain_filter
        fit = terrain.update_fit(state[:, PLACEMENT["terrain"]], legs["feet"], legs["tilt"], legs["contact"], alpha)
        state[:, PLACEMENT["terrain"]] = fit
        slope = terrain.shrink(terrain.gradient(fit), self.placement_config.terrain_deadband)
        return slope[:, None, 0] * feet[..., 0] + slope[:, None, 1] * feet[..., 1]

    def _latched(
        self,
        state: np.ndarray,
        correction: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        was_in_air: np.ndarray,
    ) -> np.ndarray:
        """Each leg's stride correction ``(n, 4, 2)`` (m/s): a stance leg keeps the one it landed
        with (changing a stance foot's sweep would drag it over the ground); a swing leg blends
        from it to the current ``correction (n, 2)``."""
        n = len(state)
        hold = state[:, PLACEMENT["stride_hold"]].reshape(n, C.N_LEGS, 2)
        now = np.broadcast_to(correction[:, None, :], hold.shape)
        out = _held_through_stance(hold, was_in_air & ~in_air, now, now, in_air, progress)
        state[:, PLACEMENT["stride_hold"]] = hold.reshape(n, -1)
        return out

    def _velocity_error(
        self,
        obs: np.ndarray,
        state: np.ndarray,
        command: np.ndarray,
        trotting: np.ndarray,
        legs: dict[str, np.ndarray],
    ) -> np.ndarray:
        """Planned (``command`` plus the sway's weave, ``legs["sway_rate"]``) minus measured body
        velocity along the commanded heading ``(n, 2)`` (m/s); 0 while standing up. Updates the
        filtered estimate."""
        v_body, valid = contact_mean(legs["foot_velocity"], legs["contact"])
        measured = heading_frame(v_body, legs["tilt"], obs[:, OBS_SLICES["heading_error"]][:, 0])
        alpha = min(self.dt / self.placement_config.velocity_filter, 1.0)
        velocity = state[:, PLACEMENT["velocity"]]
        velocity = np.where(valid[:, None], velocity + alpha * (measured - velocity), velocity)
        state[:, PLACEMENT["velocity"]] = velocity
        planned = command + legs["sway_rate"]
        return np.where(trotting[:, None], planned - velocity, 0.0)

    def _feet_down(self, obs: np.ndarray, t: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Feet ``(n, 4)`` both sensed in contact and fully loaded by the plan (the quick trot's
        where the quick steps have taken over), for the action at ``t``."""
        loaded = self._loaded(t - self.dt)
        over = state[:, PLACEMENT["quick_weight"]][:, 0] > 0.5
        if self._quick and over.any():
            loaded = np.where(over[:, None], self._loaded(t - self.dt, self._quick_planner.gait), loaded)
        return (obs[:, OBS_SLICES["foot_contact"]] > 0.5) & loaded

    def _loaded(self, t: np.ndarray, gait: TrotGait | None = None) -> np.ndarray:
        """Feet the plan (or ``gait``) has fully on the ground at run time ``t``, ``(n, 4)``: stance
        minus the load-transfer windows, where a foot half-loaded slides (a touching swing foot scuffs)."""
        g = gait or self.gait
        since_switch = g.leg_time(t - self.stand_duration)  # [0, T0): unload, air, load, stance
        return (since_switch >= g.swing_duration + g.handover) | (t < self.stand_duration)[:, None]

    def _sway_rate(self, t: np.ndarray) -> np.ndarray:
        """Velocity ``(n, 2)`` (m/s) of the planned body sway at run time ``t`` (central difference)."""
        h = 0.5 * self.dt
        gait_t = t - self.stand_duration
        return (self.sway.offset(gait_t + h) - self.sway.offset(gait_t - h)) / (2 * h)

    def _placement(
        self,
        state: np.ndarray,
        excess: np.ndarray,
        in_air: np.ndarray,
        progress: np.ndarray,
        was_in_air: np.ndarray,
        trotting: np.ndarray,
    ) -> np.ndarray:
        """Raibert offsets ``(n, 4, 2)`` (m) for a body moving ``excess`` (m/s) faster than planned,
        plus the stance widening (module doc, 5)."""
        cfg, n = self.placement_config, len(state)
        gain = cfg.raibert_gain
        target = np.clip(gain * excess, -cfg.max_placement, cfg.max_placement)  # (n, 2)
        hold = state[:, PLACEMENT["hold"]].reshape(n, C.N_LEGS, 2)
        last = state[:, PLACEMENT["placement"]].reshape(n, C.N_LEGS, 2)
        widened = state[:, PLACEMENT["widened"]] > 0  # (n, 1): a push came within ``widen_hold`` s
        targets = target[:, None, :] + np.where(widened[..., None], self._widening, 0.0)  # (n, 4, 2)
        out = _held_through_stance(hold, was_in_air & ~in_air, last, targets, in_air, progress)
        out = np.where(trotting[:, None, None], out, 0.0)
        state[:, PLACEMENT["hold"]] = np.where(trotting[:, None, None], hold, 0.0).reshape(n, -1)
        state[:, PLACEMENT["placement"]] = out.reshape(n, -1)
        return out


def _held_through_stance(
    hold: np.ndarray,
    landed: np.ndarray,
    landing: np.ndarray,
    target: np.ndarray,
    in_air: np.ndarray,
    progress: np.ndarray,
) -> np.ndarray:
    """A per-leg value ``(n, 4, 2)`` held through each stance and re-aimed in each swing: where a
    leg has just ``landed`` its ``hold`` (updated in place) becomes ``landing``; a stance leg
    gives its ``hold``, a swing leg blends from it to ``target`` over its swing (quintic in the
    airborne ``progress``, 0 at lift-off → 1 at touch-down)."""
    hold[landed] = landing[landed]
    b = _blend(progress)[..., None]
    return np.where(in_air[..., None], hold + (target - hold) * b, hold)
