"""The physics of ``num_envs`` copies of one MuJoCo model, stepped as one batch.

The physics backend is the one interface between the robots' formulas and a simulator::

    class PhysicsBackend(Protocol):
        num_envs: int             # N
        frame_skip: int           # physics steps per env step
        qpos: (N, nq)             # the state, after the last reset or step
        qvel: (N, nv)
        xpos: (N, nbody, 3)       # body positions of the last forward pass (as MjData.xpos
                                  # after mj_step: one physics step behind the state)
        cfrc_ext: (N, nbody, 6)   # mj_rnePostConstraint's external forces after the step;
                                  # zero after a reset; only where the robot needs them
        sensordata: (N, nsensordata)  # the sensors of the last forward pass (as xpos)
        def field(name) -> (N, ...)   # another MjData field of the last forward pass (as
                                      # xpos), one the robot asked for (Humanoid: cinert)
        def reset(rows (r,), qpos (r, nq), qvel (r, nv)) -> None
            # mj_resetData, set qpos and qvel, mj_forward, for the given envs
        def step(rows (r,) | None, ctrl (r, frame_skip, nu)) -> actuator_force (r, frame_skip, nu)
            # one mj_step per command row, the solver's warm start carried over, for the
            # given envs (None: all); returns the force each actuator applied at each step
        actuator_velocity: (N, frame_skip, nu)   # after each physics step of the last step
        def state_arrays() -> dict of arrays   # what a step changes, for an exact resume
        def load_state_arrays(arrays) -> None  # put it back into a backend of the same model

:class:`MujocoBatchBackend` implements it with ``mujoco.batch.Batch``: its state rows are
``mjSTATE_INTEGRATION``, which includes ``qacc_warmstart``, so that consecutive env steps
continue the solver exactly as one ``MjData`` does, and its ``rollout`` takes the open-loop
commands of every substep. (``mujoco.rollout`` takes the same commands but returns
``mjSTATE_FULLPHYSICS`` states without the warm start, so every env step would restart the
constraint solver cold and the contact robots would drift from the single env.) A GPU backend
(MuJoCo Warp or MJX) implements the same methods on device arrays, with the CPG in torch or
JAX beside it; the robots' formulas only read the arrays above.
"""

from __future__ import annotations

from typing import Any, Protocol

import mujoco
import numpy as np
from mujoco import batch as mj_batch
from numpy.typing import NDArray

__all__ = ["FloatArray", "IntArray", "MujocoBatchBackend", "PhysicsBackend"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class PhysicsBackend(Protocol):
    """Steps the physics of ``num_envs`` copies of one model (see the module docstring)."""

    num_envs: int
    frame_skip: int

    @property
    def qpos(self) -> FloatArray: ...

    @property
    def qvel(self) -> FloatArray: ...

    @property
    def xpos(self) -> FloatArray: ...

    @property
    def cfrc_ext(self) -> FloatArray: ...

    @property
    def actuator_velocity(self) -> FloatArray: ...

    @property
    def sensordata(self) -> FloatArray: ...

    def field(self, name: str) -> FloatArray: ...

    def reset(self, rows: IntArray, qpos: FloatArray, qvel: FloatArray) -> None: ...

    def step(self, rows: IntArray | None, ctrl: FloatArray) -> FloatArray: ...

    def state_arrays(self) -> dict[str, np.ndarray]: ...

    def load_state_arrays(self, arrays: dict[str, Any]) -> None: ...


class MujocoBatchBackend:
    """:class:`PhysicsBackend` on ``mujoco.batch.Batch``: C++ threads, exact warm start.

    Results are bit for bit those of one ``MjData`` per env stepped with ``mj_step``, at any
    thread count. ``num_threads=0`` uses every core. One difference from ``mj_step`` remains:
    an env whose MuJoCo warning counters rise (a diverging simulation) stops stepping for the
    rest of that env step, where ``mj_step`` would go on.

    ``cfrc_ext=True`` (the Ant) costs one C call per env and step, in a Python loop: Gymnasium
    computes ``cfrc_ext`` with ``mj_rnePostConstraint`` on the ``MjData`` that ``mj_step``
    leaves, whose contacts are those of the integrator's last RK4 stage. No batched MuJoCo
    output holds them: ``mujoco.rollout`` and ``mujoco.batch`` return states and per-stage
    fields, and an acceleration sensor (which makes the forward pass call
    ``mj_rnePostConstraint``) fires at the first RK4 stage and so gives other forces. The batch
    is therefore persistent (one ``MjData`` per env) and each env's data is copied out and
    completed after the step: about 32 us per env, some 6 % of the Ant's physics.

    ``fields`` names further ``MjData`` fields the robot's formulas read (the Humanoid's
    ``cinert``, ``cvel``, ``qfrc_actuator``, ``xipos``): bound to the batch as ``qpos`` is,
    they hold after every step what ``MjData`` holds after ``mj_step``, bit for bit. They are
    outputs of the forward pass, which the next step recomputes: not part of the state.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        num_envs: int,
        frame_skip: int,
        *,
        num_threads: int = 0,
        cfrc_ext: bool = False,
        fields: tuple[str, ...] = (),
    ) -> None:
        self.model = model
        self.num_envs, self.frame_skip = int(num_envs), int(frame_skip)
        self.batch = mj_batch.Batch(
            model, self.num_envs, nthread=int(num_threads), persistent=cfrc_ext
        )
        self.num_threads = self.batch.nthread
        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._xpos = self.batch.bind("xpos")
        # Bound (copied out after every call) only for models that have sensors.
        self._sensordata = (
            self.batch.bind("sensordata") if model.nsensordata else np.zeros((self.num_envs, 0))
        )
        self._with_cfrc_ext = cfrc_ext
        self._fields = {name: self.batch.bind(name) for name in fields}
        self._scratch = mujoco.MjData(model)
        self._cfrc_ext = np.zeros((self.num_envs, model.nbody, 6))
        self._force = np.zeros((self.num_envs, self.frame_skip, model.nu))
        self._velocity = np.zeros((self.num_envs, self.frame_skip, model.nu))
        self._record = {"actuator_force": self._force, "actuator_velocity": self._velocity}

    @property
    def qpos(self) -> FloatArray:
        return self._qpos

    @property
    def qvel(self) -> FloatArray:
        return self._qvel

    @property
    def xpos(self) -> FloatArray:
        return self._xpos

    @property
    def cfrc_ext(self) -> FloatArray:
        return self._cfrc_ext

    @property
    def actuator_velocity(self) -> FloatArray:
        return self._velocity

    @property
    def sensordata(self) -> FloatArray:
        return self._sensordata

    def field(self, name: str) -> FloatArray:
        """The bound ``MjData`` field ``name``, ``(N, ...)``; a KeyError names the bound ones."""
        if name not in self._fields:
            raise KeyError(f"field {name!r} is not bound; this backend has {sorted(self._fields)}")
        return self._fields[name]

    def reset(self, rows: IntArray, qpos: FloatArray, qvel: FloatArray) -> None:
        """As Gymnasium's ``reset``: ``mj_resetData``, then ``set_state`` (``mj_forward``)."""
        self.batch.reset(rows, stage=mujoco.mjtStage.mjSTAGE_NONE)
        self._qpos[rows] = qpos
        self._qvel[rows] = qvel
        self.batch.forward(rows)
        # mj_forward computes no cfrc_ext without a sensor: the single env's stays zero.
        self._cfrc_ext[rows] = 0.0

    def step(self, rows: IntArray | None, ctrl: FloatArray) -> FloatArray:
        """``frame_skip`` physics steps of the envs ``rows`` (None: all), one per command."""
        record = ("actuator_force", "actuator_velocity")
        if rows is None:
            self.batch.rollout(self.frame_skip, ctrl, record=record, out=self._record)
            force = self._force
        else:
            out = self.batch.rollout(self.frame_skip, ctrl, record=record, ids=rows)
            force = out["actuator_force"]
            self._velocity[rows] = out["actuator_velocity"]
        if self._with_cfrc_ext:
            self._complete_cfrc_ext(range(self.num_envs) if rows is None else rows.tolist())
        return force

    def state_arrays(self) -> dict[str, np.ndarray]:
        """The state rows (``mjSTATE_INTEGRATION``, warm start included) and the outputs a
        step leaves that are read before the next one recomputes them."""
        return {
            "state": np.array(self.batch.state),
            "cfrc_ext": self._cfrc_ext.copy(),
            "actuator_velocity": self._velocity.copy(),
        }

    def load_state_arrays(self, arrays: dict[str, Any]) -> None:
        """Put :meth:`state_arrays` of a backend of the same model and size back."""
        state = np.asarray(arrays["state"])
        if state.shape != self.batch.state.shape:
            raise ValueError(
                f"physics state must have shape {self.batch.state.shape}, got {state.shape}"
            )
        self.batch.state[...] = state
        self._cfrc_ext[...] = arrays["cfrc_ext"]
        self._velocity[...] = arrays["actuator_velocity"]

    def _complete_cfrc_ext(self, rows: Any) -> None:
        """``mj_rnePostConstraint`` per env, as Gymnasium's ``do_simulation`` ends (see above)."""
        model, scratch, out = self.model, self._scratch, self._cfrc_ext
        for i in rows:
            self.batch.get_data(i, scratch)
            mujoco.mj_rnePostConstraint(model, scratch)
            out[i] = scratch.cfrc_ext
