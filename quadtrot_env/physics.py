"""The physics under the step pipeline: N simulations of one model, as ``(N, ...)`` arrays.

Two backends expose the same arrays and calls to :class:`~quadtrot_env.pipeline.StepPipeline`:

* :class:`DataPhysics`: one robot on one ``MjData`` (N = 1), the single env's. Its arrays are live
  ``(1, ...)`` views of the env's ``data``, so ``env.data``, rendering and any ``mj_*`` call on
  ``env.model``/``env.data`` see the same simulation.
* :class:`BatchPhysics`: N robots in one ``mujoco.batch.Batch``, stepped on MuJoCo's C thread pool
  (bit-identical to a loop over one ``MjData`` per simulation, at any thread count). Per-robot
  model values (trunk mass and inertia, friction, actuator gains) are the batch's per-simulation
  fields (``Batch.expand``, then ``Batch.set_const``); a heightfield cannot be expanded, so with
  terrain every robot gets its own copy of the model instead (``Batch.set_models``), edited in place.

``fields_of(i)`` is where robot ``i``'s model values live, written by
:meth:`quadtrot_env.world.World.apply` (MjModel attribute names in both cases).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import batch as mjbatch

_EXPANDED = (
    "body_mass",
    "body_ipos",
    "body_inertia",
    "body_iquat",
    "geom_friction",
    "actuator_gainprm",
    "actuator_biasprm",
)
"""Model fields an episode may change (:meth:`quadtrot_env.world.World.apply`)."""


class DataPhysics:
    """One simulation on ``model``/``data`` (see the module doc)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self.n = 1
        self.qpos, self.qvel = data.qpos[None], data.qvel[None]
        self.ctrl, self.xfrc_applied = data.ctrl[None], data.xfrc_applied[None]
        self.sensordata, self.geom_xpos = data.sensordata[None], data.geom_xpos[None]
        self.actuator_force = data.actuator_force[None]
        self.warnings = data.warning.number[None]
        self.time = np.zeros(1)  # data.time is a scalar: copied here after every call

    def step(self, nstep: int, ids: np.ndarray | None = None) -> None:
        mujoco.mj_step(self.model, self.data, nstep=nstep)
        self.time[0] = self.data.time

    def reset(self, ids: np.ndarray | None = None) -> None:
        """The model's defaults (``mj_resetData``), derived fields not computed."""
        mujoco.mj_resetData(self.model, self.data)
        self.time[0] = self.data.time

    def forward(self, ids: np.ndarray | None = None) -> None:
        mujoco.mj_forward(self.model, self.data)

    def fields_of(self, i: int) -> mujoco.MjModel:
        return self.model

    def set_const(self, ids: Sequence[int]) -> None:
        mujoco.mj_setConst(self.model, self.data)

    def close(self) -> None:
        pass


class _SimulationFields:
    """Simulation ``i``'s per-simulation model fields of a batch, by MjModel attribute name."""

    def __init__(self, batch: mjbatch.Batch, i: int) -> None:
        self._batch, self._i = batch, i

    def __getattr__(self, name: str) -> np.ndarray:
        return self._batch.expand(name)[self._i]


class BatchPhysics:
    """``n`` simulations of ``model`` in a ``mujoco.batch.Batch`` on ``nthread`` threads (0: all CPUs).

    Args:
        own_models: give every simulation its own copy of ``model`` (``Batch.set_models``), for
            model values a batch cannot expand (terrain heightfields).
    """

    def __init__(self, model: mujoco.MjModel, n: int, nthread: int = 0, own_models: bool = False) -> None:
        self.model = model
        self.n = n
        self.batch = b = mjbatch.Batch(model, n, nthread=nthread)
        self.qpos, self.qvel = b.bind("qpos"), b.bind("qvel")
        self.ctrl, self.xfrc_applied = b.bind("ctrl"), b.bind("xfrc_applied")
        self.sensordata, self.geom_xpos = b.bind("sensordata"), b.bind("geom_xpos")
        self.actuator_force = b.bind("actuator_force")
        self.warnings = b.warning[:, :, 1]  # (n, mjNWARNING): each warning's count since reset
        self.time = b.bind("time")
        self.models: list[mujoco.MjModel] | None = None
        self._scratch: mujoco.MjData | None = None
        if own_models:
            self.models = [copy.copy(model) for _ in range(n)]
            b.set_models(self.models)
            self._scratch = mujoco.MjData(model)
        else:
            for name in _EXPANDED:
                b.expand(name)

    @property
    def nthread(self) -> int:
        return self.batch.nthread

    def step(self, nstep: int, ids: np.ndarray | None = None) -> None:
        self.batch.step(ids, nstep)

    def reset(self, ids: np.ndarray | None = None) -> None:
        self.batch.reset(ids, stage=mujoco.mjtStage.mjSTAGE_NONE)

    def forward(self, ids: np.ndarray | None = None) -> None:
        self.batch.forward(ids)

    def fields_of(self, i: int) -> Any:
        return self.models[i] if self.models is not None else _SimulationFields(self.batch, i)

    def set_const(self, ids: Sequence[int]) -> None:
        if self.models is None:
            self.batch.set_const(np.asarray(ids, dtype=np.int32))
            return
        for i in ids:
            mujoco.mj_setConst(self.models[i], self._scratch)
        self.batch.set_models(self.models)  # edited models are read again

    def model_of(self, i: int) -> mujoco.MjModel:
        """A copy of simulation ``i``'s model, per-simulation values included."""
        return self.batch.get_model(i)

    def data_of(self, i: int) -> mujoco.MjData:
        """Simulation ``i``'s state (derived fields recomputed with its model)."""
        model = self.model_of(i)
        data = self.batch.get_data(i)
        mujoco.mj_forward(model, data)
        return data

    def close(self) -> None:
        self.models = None
