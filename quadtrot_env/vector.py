"""The native vector env of ``QuadTrot-v0``: N robots in one ``mujoco.batch.Batch``.

``gymnasium.make_vec("QuadTrot-v0", num_envs=N, **kwargs)`` (its default, ``vectorization_mode=
"vector_entry_point"``) returns a :class:`QuadTrotVectorEnv`. Each step runs the step pipeline of
the single env (:mod:`quadtrot_env.pipeline`) once for all N robots: the N physics simulations on
MuJoCo's C thread pool, and plan, IK, contacts, observation, reward and termination in compiled
kernels that loop over the robots; no Python loop over robots. Gymnasium 1.x vector semantics:

* ``reset(seed=s)`` seeds robot ``i`` with ``s + i`` (a list gives each robot its own seed;
  ``None`` keeps each robot's generator); ``options={"reset_mask": mask}`` resets some robots.
* autoreset: ``"next_step"`` by default (the step after an episode ends resets that robot and
  returns its first observation, with reward 0 and no termination); ``autoreset_mode="same_step"``
  resets it in the same step, with ``infos["final_obs"]`` and ``infos["final_info"]``.
* ``infos`` batch the single env's keys, each with its ``_key`` mask.
* ``single_observation_space`` / ``single_action_space`` are the single env's spaces.

Robot ``i`` after ``reset(seed=s)`` walks exactly the episodes of ``gym.make("QuadTrot-v0",
**kwargs)`` reset with seed ``s + i`` (the same arithmetic; tested), scenarios and domain
randomisation included: per-robot trunk mass, payload, friction and actuator gains are the
batch's per-simulation model fields; with terrain (``terrain_amplitude > 0``) each robot gets its
own copy of the model (``Batch.set_models``), because a heightfield cannot be a per-simulation
field. Pushes and IMU faults are per robot, and so are commands: each robot's heading reference
and command timeline are its own, and :meth:`QuadTrotVectorEnv.set_yaw_rates` gives robots their
own yaw-rate commands (the forward speed fixes the gait, so it is the batch's).

Extra arguments: ``num_threads`` (the batch's threads; default: one per CPU, at most N),
``autoreset_mode``, ``max_episode_steps`` (an earlier truncation, as ``TimeLimit`` would).
No rendering: render one robot with ``gym.make`` and its seed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from quadtrot_env import constants as C
from quadtrot_env.config import QuadTrotConfig
from quadtrot_env.gait import check_command
from quadtrot_env.info import RESET_INFO_KEYS, reset_info, step_info
from quadtrot_env.model import default_scene_path
from quadtrot_env.physics import BatchPhysics
from quadtrot_env.pipeline import StepPipeline, TrotSetup
from quadtrot_env.tables import COMMAND, OUTCOME, PARAMS
from quadtrot_env.world import build_model

_TERMINATED, _TRUNCATED = OUTCOME.index("terminated"), OUTCOME.index("truncated")


def _autoreset_mode(value: AutoresetMode | str) -> AutoresetMode:
    """An :class:`AutoresetMode`, from itself, its value (``"NextStep"``) or its name (``"next_step"``)."""
    modes = {AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP}
    for mode in modes:
        if value in (mode, mode.value, mode.name.lower()):
            return mode
    raise ValueError(f"autoreset_mode must be one of {sorted(m.name.lower() for m in modes)}; got {value!r}")


class QuadTrotVectorEnv(VectorEnv):
    """``num_envs`` ``QuadTrot-v0`` robots stepped together (see the module doc)."""

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        num_envs: int = 1,
        num_threads: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **kwargs: Any,
    ) -> None:
        if not (isinstance(num_envs, (int, np.integer)) and not isinstance(num_envs, bool) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1; got {num_envs!r}")
        num_envs = int(num_envs)
        if render_mode is not None:
            raise ValueError(
                f"{type(self).__name__} does not render; render one robot with gym.make (got {render_mode!r})"
            )
        mode = _autoreset_mode(autoreset_mode)
        self.config = cfg = QuadTrotConfig.from_kwargs(**kwargs)
        self.kwargs = dict(kwargs)
        path = Path(default_scene_path() if cfg.xml_file is None else cfg.xml_file)
        if not path.expanduser().is_file():
            raise FileNotFoundError(f"MJCF model file not found: {path}")
        self.model_path = path
        self.model = build_model(cfg, path)
        self.setup = setup = TrotSetup(cfg, self.model, path)
        if max_episode_steps is not None:
            setup.max_steps = min(setup.max_steps, int(max_episode_steps))
            setup.params[PARAMS.index("max_steps")] = setup.max_steps
        threads = min(os.cpu_count() or 1, num_envs) if num_threads is None else int(num_threads)
        self.physics = BatchPhysics(self.model, num_envs, threads, own_models=setup.world.terrain is not None)
        self.pipeline = StepPipeline(setup, self.physics)
        self.num_envs = num_envs
        self.autoreset_mode = mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode, "render_fps": round(1.0 / setup.dt)}
        self.render_mode = None
        self.single_observation_space = setup.observation_space
        self.single_action_space = setup.action_space
        self.observation_space = batch_space(setup.observation_space, num_envs)
        self.action_space = batch_space(setup.action_space, num_envs)
        self.world, self.kinematics, self.gait, self.planner = setup.world, setup.kinematics, setup.gait, setup.planner
        self.nominal_feet, self.home_feet, self.dt = setup.nominal_feet, setup.home_feet, setup.dt
        self._rngs: list[np.random.Generator | None] = [None] * num_envs
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._all_true = np.ones(num_envs, dtype=bool)
        self._was_reset = False

    # --- what the PI reference reads (as from the single env) ----------------------------------

    def nominal_model(self) -> Any:
        """A copy of the model as built, before any episode (:meth:`~quadtrot_env.pipeline.TrotSetup.nominal_model`)."""
        return self.setup.nominal_model()

    def set_commands(self, commands: Any, ids: Any = None) -> None:
        """Command robots ``ids`` (all by default) with ``commands`` (``(vx m/s, vy m/s, ωz rad/s)``,
        one ``(3,)`` for all or ``(len(ids), 3)``), from each one's next reset on. The gait (period,
        stance depth) is the batch's config's; a command strides the feet within it, so robot ``i``
        walks the episodes of ``gym.make("QuadTrot-v0", **kwargs)`` with its command's strides (not
        those of a single env made with the command, which picks its own cadence). Raises
        a ValueError for a command out of range or out of the legs' reach."""
        rows = self._rows(ids)
        values = np.asarray(commands, dtype=np.float64)
        if values.shape not in ((3,), (len(rows), 3)):
            raise ValueError(
                f"commands must be one (vx, vy, yaw_rate) of shape (3,) or one per robot, ({len(rows)}, 3); "
                f"got shape {values.shape}"
            )
        values = np.broadcast_to(values, (len(rows), 3))
        distinct = np.unique(values, axis=0)
        for command in distinct:
            check_command(*(float(c) for c in command))
        self.setup.check_reachable(distinct)
        self.pipeline.next_commands[rows] = values

    def set_yaw_rates(self, yaw_rate: Any, ids: Any = None) -> None:
        """:meth:`set_commands` with only the yaw rate changed (rad/s, one value or one per robot,
        within ±1): robot ``i`` then walks the episodes of ``gym.make("QuadTrot-v0",
        yaw_rate=yaw_rate[i], gait_period=..., step_length=..., **kwargs)`` with the batch's gait."""
        rows = self._rows(ids)
        rates = np.asarray(yaw_rate, dtype=np.float64)
        if rates.shape not in ((), (len(rows),)):
            raise ValueError(f"yaw_rate must be one value or one per robot, ({len(rows)},); got shape {rates.shape}")
        rates = np.broadcast_to(rates, rows.shape)
        commands = self.pipeline.next_commands[rows].copy()
        commands[:, COMMAND.index("yaw_rate")] = rates
        self.set_commands(commands, rows)

    def _rows(self, ids: Any) -> np.ndarray:
        """The robots ``ids`` names: all for ``None``, else integer ids in ``[0, num_envs)`` or a bool
        mask of length ``num_envs``."""
        n = self.num_envs
        if ids is None:
            return np.arange(n)
        a = np.asarray(ids)
        if a.dtype == np.bool_:
            if a.shape != (n,):
                raise ValueError(f"ids as a bool mask must have shape ({n},); got {a.shape}")
            return np.flatnonzero(a)
        if a.ndim > 1 or (a.size and not np.issubdtype(a.dtype, np.integer)):
            raise ValueError(f"ids must be integer robot ids or a bool mask of length {n}; got {ids!r}")
        rows = a.astype(np.int64).reshape(-1)
        bad = rows[(rows < 0) | (rows >= n)]
        if bad.size:
            raise ValueError(f"ids must lie in [0, {n - 1}]; got {bad.tolist()}")
        return rows

    @property
    def commands(self) -> np.ndarray:
        """Each robot's command in its current episode, ``(n, 3)``: forward, lateral (m/s), yaw rate (rad/s)."""
        return self.pipeline.commands.copy()

    @property
    def max_episode_steps(self) -> int:
        return self.setup.max_steps

    @property
    def num_threads(self) -> int:
        return self.physics.nthread

    @property
    def rngs(self) -> list[np.random.Generator | None]:
        """Each robot's generator (its ``np_random``)."""
        return list(self._rngs)

    # --- Gymnasium vector API --------------------------------------------------------------------

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        self._check_open()
        n = self.num_envs
        seeds = _seeds(seed, n)
        mask = self._all_true
        if options is not None and "reset_mask" in options:
            mask = np.asarray(options["reset_mask"])
            if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
                raise ValueError(f"options['reset_mask'] must be a bool array of shape ({n},) with a True")
        ids = np.flatnonzero(mask)
        for i in ids:
            if seeds[i] is not None or self._rngs[i] is None:
                self._rngs[i], _ = seeding.np_random(seeds[i])
        self._reset_rows(ids)
        self._autoreset[ids] = False
        self._was_reset = True
        infos = self._reset_infos(mask)
        return self.pipeline.observation.copy(), infos

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        self._check_open()
        if not self._was_reset:
            raise RuntimeError(f"{type(self).__name__}.step called before reset(); call reset() first")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, C.N_JOINTS):
            raise ValueError(f"actions must have shape ({self.num_envs}, {C.N_JOINTS}); got {a.shape}")
        p = self.pipeline
        resetting = self._autoreset.any()
        if resetting:  # next-step autoreset: those robots start over, the others step
            self._reset_rows(np.flatnonzero(self._autoreset))
            stepping = np.flatnonzero(~self._autoreset)
            if len(stepping):
                self._before_step(stepping)
                p.step(a, stepping)
            stepped = ~self._autoreset
        else:
            self._before_step(p.all_rows)
            p.step(a)
            stepped = self._all_true
        terminated = p.outcome[:, _TERMINATED].astype(bool)
        truncated = p.outcome[:, _TRUNCATED].astype(bool)
        rewards_ = p.reward.copy()
        infos = self._step_infos(stepped)
        if resetting:
            terminated[~stepped] = truncated[~stepped] = False
            rewards_[~stepped] = 0.0
            for key in RESET_INFO_KEYS:
                infos[f"_{key}"] = self._all_true.copy()
        done = terminated | truncated
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            if done.any():
                self._reset_in_step(done, infos)
        else:
            self._autoreset = done
        return p.observation.copy(), rewards_, terminated, truncated, infos

    def _reset_in_step(self, done: np.ndarray, infos: dict[str, Any]) -> None:
        """Same-step autoreset of the ``done`` robots: their last observation and info go to
        ``infos["final_obs"]`` / ``infos["final_info"]``, their top-level info becomes the reset's."""
        p = self.pipeline
        ids = np.flatnonzero(done)
        final_obs = np.full(self.num_envs, None, dtype=object)
        for i in ids:
            final_obs[i] = p.observation[i].copy()
        final_info = {k: (v & done if k.startswith("_") else v.copy()) for k, v in infos.items()}
        self._reset_rows(ids)
        for key in list(infos):
            if key.startswith("_"):
                infos[key] = infos[key] & ~done
        infos["time"][ids] = p.report_time[ids]
        infos["physics_error"][ids] = False
        for key in RESET_INFO_KEYS:
            infos[f"_{key}"] = self._all_true.copy()
        infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
        infos["final_info"], infos["_final_info"] = final_info, done.copy()

    def _reset_rows(self, ids: np.ndarray) -> None:
        """Start new episodes for robots ``ids`` (every reset path comes here)."""
        self.pipeline.reset(ids, self._rngs)

    def _before_step(self, rows: np.ndarray) -> None:
        """Called before robots ``rows`` step (a subclass's hook; nothing here)."""

    def _reset_infos(self, mask: np.ndarray) -> dict[str, Any]:
        return _masked(reset_info(self.pipeline), mask)

    def _step_infos(self, mask: np.ndarray) -> dict[str, Any]:
        """The single env's ``info`` keys as ``(n, ...)`` arrays, each with its ``_key`` mask."""
        return _masked(step_info(self.pipeline, self.pipeline.foot_pos()), mask)

    def _check_open(self) -> None:
        if self.closed:
            raise RuntimeError(f"{type(self).__name__} is closed; make a new one")

    def close_extras(self, **kwargs: Any) -> None:
        self.physics.close()

    def __repr__(self) -> str:
        return f"{type(self).__name__}(num_envs={self.num_envs}, num_threads={self.num_threads}, {self.kwargs})"


def _seeds(seed: Any, n: int) -> list[int | None]:
    """Each robot's seed from ``reset(seed=...)``: ``s + i`` for an integer ``s`` (numpy ones too),
    ``None`` for all, or a list of ``n`` integers or ``None``."""

    def is_int(value: Any) -> bool:
        return isinstance(value, (int, np.integer)) and not isinstance(value, bool)

    if seed is None:
        return [None] * n
    if is_int(seed):
        return [int(seed) + i for i in range(n)]
    if isinstance(seed, (list, tuple, np.ndarray)) and all(s is None or is_int(s) for s in seed):
        if len(seed) != n:
            raise ValueError(f"seed must be an integer, None or a list of num_envs={n} seeds; got {len(seed)} seeds")
        return [None if s is None else int(s) for s in seed]
    raise ValueError(f"seed must be an integer, None or a list of num_envs={n} integers or None; got {seed!r}")


def _masked(values: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """Gymnasium's vector info: each key with its ``_key`` mask of the robots it holds for."""
    infos: dict[str, Any] = {}
    for key, value in values.items():
        infos[key], infos[f"_{key}"] = value, mask.copy()
    return infos
