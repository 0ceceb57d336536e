"""The reference runtime of an exported policy on a robot: NumPy and onnxruntime only.

``python -m agents.export RUN_DIR --out DIR`` writes ``policy.onnx`` (the deterministic actor,
the run's observation normalisation folded in) and ``deploy.json`` (the deploy contract,
:func:`cpg_env.contract.deploy_contract`). :class:`Controller` reads both. At each control
step it takes the robot's observation (the ``source: "robot"`` blocks of the contract's
observation layout), appends its own CPG state where the policy saw it, runs the network, and
advances the CPG layer (the joint-space CPG, or the foot-space CPG with its trajectory and
inverse kinematics, or a raw twin's affine map) over the control step: it returns the servo
targets (or motor commands) of every physics step, in actuator order, the values the env wrote
to MuJoCo's ``ctrl``.

It imports neither torch, Stable-Baselines3, Gymnasium nor MuJoCo: the CPG
(:mod:`cpg_env.cpg`), the legs (:mod:`cpg_env.legs`) and the foot trajectory
(:mod:`cpg_env.foot_trajectory`) are NumPy, and are the env's own code. The contract's fields:
docs/deploy.md.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cpg_env.cpg import CPG, nearest_shifts
from cpg_env.foot_trajectory import CommandPrior, FootTrajectory, foot_features, prior_inputs
from cpg_env.legs import LegGeometry, Legs

__all__ = ["FORMAT", "FORMAT_VERSION", "LAYER_KINDS", "Controller", "DeployError"]

FloatArray = NDArray[np.float64]

FORMAT = "cpg-env deploy contract"
FORMAT_VERSION = 1
LAYER_KINDS = ("raw", "joint_cpg", "foot_cpg")
POLICY_FILE, CONTRACT_FILE = "policy.onnx", "deploy.json"
INPUT_NAME, OUTPUT_NAME = "observation", "action"


class DeployError(ValueError):
    """A contract that does not match what the controller is given; its message is one line."""


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _array(x: Any) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def _make_cpg(spec: dict[str, Any]) -> CPG:
    return CPG(
        spec["n"], R=0.0, omega=0.0, mu=_array(spec["mu"]), a=_array(spec["a"]),
        b=_array(spec["b"]), dt=spec["dt"], coupling=[list(p) for p in spec["coupling"]],
    )  # fmt: skip


class _Raw:
    """A raw twin: ``ctrl = offset + scale * clip(action)``, held over the control step."""

    def __init__(self, spec: dict[str, Any], frame_skip: int) -> None:
        self.offset, self.scale = _array(spec["ctrl_offset"]), _array(spec["ctrl_scale"])
        clip = _array(spec["clip"])
        self.low, self.high = clip[:, 0], clip[:, 1]
        self.frame_skip = frame_skip

    def reset(self, phase: FloatArray | None, rng: np.random.Generator, command: Any) -> None:
        pass

    def features(self) -> FloatArray:
        return np.zeros(0)

    def targets(self, action: FloatArray, command: Any) -> FloatArray:
        a = np.minimum(np.maximum(action, self.low), self.high)
        return np.tile(self.offset + self.scale * a, (self.frame_skip, 1))

    def phase(self) -> FloatArray:
        return np.zeros(0)


def _draw_phase(rule: dict[str, Any], n: int, rng: np.random.Generator) -> FloatArray:
    """The reset's phases by the env's rule: fixed; uniform per oscillator; or a gait's
    pattern plus one uniform offset."""
    if rule["kind"] == "fixed":
        return _array(rule["phases"])
    if rule["kind"] == "uniform":
        return rng.uniform(0.0, 2.0 * np.pi, n)
    return _array(rule["phases"]) + rng.uniform(0.0, 2.0 * np.pi)


def _gait_index(gait_command: dict[str, Any] | None, gait: str) -> int:
    """The index of ``gait`` in a contract's gait command; a DeployError names the choices."""
    if gait_command is None:
        raise DeployError("this contract's layer has no gait command (it was exported "
                          "without gaits)")  # fmt: skip
    gaits = gait_command["gaits"]
    if gait not in gaits:
        raise DeployError(f"gait must be one of {gaits}, got {gait!r}")
    return int(gaits.index(gait))


class _JointCPG:
    """The joint-space CPG (:class:`cpg_env.CPGAction`): ``u = u0 + clip(a) @ U``, the CPG
    rolled out over the physics steps, its outputs (scaled in torque mode) in actuator
    order."""

    def __init__(self, spec: dict[str, Any], frame_skip: int) -> None:
        self.cpg = _make_cpg(spec["cpg"])
        self.n = self.cpg.n
        self.u0, self.U = _array(spec["u0"]), _array(spec["U"])
        self.feature_scale = _array(spec["feature_scale"])
        mid, half = spec["ctrl_mid"], spec["ctrl_half"]
        self.mid = None if mid is None else _array(mid)
        self.half = None if half is None else _array(half)
        order = spec["actuator_order"]
        self.order = None if order is None else np.asarray(order, dtype=int)
        self.init_phase = spec["init_phase"]
        rest = spec.get("rest_offset")  # absent from contracts written before it
        self.rest_offset = None if rest is None else _array(rest)
        self.frame_skip = frame_skip
        #: the gait command (None without one): the gaits and each one's shifts, as given
        self.gait_command = spec.get("gait_command")
        self.gait_index = 0
        if self.gait_command is not None:
            self.gait_index = self.gait_command["gaits"].index(spec["gait"])
            self._base = _array(self.gait_command["shifts"])

    def set_gait(self, gait: str) -> None:
        """Switch to ``gait`` from the next step, as the env's ``set_gait`` does (the shifts
        as given)."""
        self.gait_index = _gait_index(self.gait_command, gait)
        self.u0[self.cpg.input_slices["dp"]] = self._base[self.gait_index]

    def reset(self, phase: FloatArray | None, rng: np.random.Generator, command: Any) -> None:
        phase = _draw_phase(self.init_phase, self.n, rng) if phase is None else phase
        self.cpg.set_inputs(self.u0, validate=False)
        self.cpg.reset(phase, at_rest=True, rest_offset=self.rest_offset)

    def features(self) -> FloatArray:
        state, n = self.cpg.state[0], self.n
        phi = state[:n]
        out = np.concatenate([np.sin(phi), np.cos(phi), state[n:] * self.feature_scale])
        if self.gait_command is None:
            return out
        return np.concatenate([out, np.eye(len(self._base))[self.gait_index]])

    def targets(self, action: FloatArray, command: Any) -> FloatArray:
        a = np.minimum(np.maximum(action, -1.0), 1.0)
        self.cpg.set_inputs(self.u0 + a @ self.U, validate=False)
        x = self.cpg.rollout(self.frame_skip)
        if self.mid is not None and self.half is not None:
            x = self.mid + self.half * x
        return x if self.order is None else x[..., self.order]

    def phase(self) -> FloatArray:
        return self.cpg.state[0][: self.n]


class _FootCPG:
    """The foot-space CPG (:class:`cpg_env.foot_space.FootSpaceCPG`): CPG inputs from the action
    (or from the command prior and its corrections), the CPG's states over the physics steps,
    CPG-RL's foot trajectory and the legs' IK (plus the twin's joint residuals)."""

    def __init__(self, spec: dict[str, Any], frame_skip: int, nu: int) -> None:
        self.cpg = _make_cpg(spec["cpg"])
        self.n = self.cpg.n
        self.legs = Legs([
            LegGeometry(leg["name"], _array(leg["hip"]), leg["hip_offset"], leg["side"],
                        leg["thigh"], leg["calf"], leg["foot_radius"], _array(leg["ranges"]),
                        tuple(leg["joints"]), leg.get("thigh_angle", 0.0),
                        leg.get("calf_angle", 0.0), tuple(leg.get("signs", (1.0, 1.0, 1.0))))
            for leg in spec["legs"]
        ])  # fmt: skip
        t = spec["trajectory"]
        self.trajectory = FootTrajectory(
            t["step_length"], t["body_height"], t["ground_clearance"], t["ground_penetration"],
            _array(t["nominal_xy"]), linear_stance=t["linear_stance"], lift_step=t["lift_step"],
        )  # fmt: skip
        self.servos = np.asarray(spec["servos"], dtype=int)
        self.steers = bool(spec["steers"])
        self.u0, self.U = _array(spec["u0"]), _array(spec["U"])
        self.u_reset = _array(spec["u_reset"])
        self.feature_scale = _array(spec["feature_scale"])
        self.init_phase = spec["init_phase"]
        self.residual = spec["joint_residual"]
        self.prior: CommandPrior | None = None
        p = spec["prior"]
        if p is not None:
            self.prior = CommandPrior(
                p["frequency"], p["step_forward"], p["step_backward"], p["step_lateral"],
                p["lift_step"], p["correction_step"], p["correction_frequency"],
                _array(p["reference_xy"]), p["duty"],
            )  # fmt: skip
            self.prior_dp = _array(p["phase_shifts"])
        self.frame_skip = frame_skip
        self.commands = np.zeros((frame_skip, nu))
        #: the gait command (None without one): the gaits, each one's shifts and phases
        self.gait_command = spec.get("gait_command")
        self.gait_index = 0
        if self.gait_command is not None:
            self.gait_index = self.gait_command["gaits"].index(spec["gait"])
            self._base = _array(self.gait_command["shifts"])
            self._patterns = _array(self.gait_command["patterns"])

    def set_gait(self, gait: str) -> None:
        """Switch to ``gait`` from the next step, as the env's ``set_gait`` does."""
        self.gait_index = _gait_index(self.gait_command, gait)
        where = self.cpg.input_slices["dp"]
        self._use_shifts(nearest_shifts(self._base[self.gait_index], self.u0[where]))

    def _use_shifts(self, dp: FloatArray) -> None:
        where = self.cpg.input_slices["dp"]
        self.u0[where] = dp
        self.u_reset[where] = dp
        if self.prior is not None:
            self.prior_dp = dp.copy()

    def _prior_inputs(self, command: FloatArray, action: FloatArray | None) -> FloatArray:
        """The prior's CPG inputs; ``action`` None at a reset (no correction, and the step
        directions not yet the CPG's)."""
        assert self.prior is not None
        corrections = None if self.residual is not None or action is None else action[None]
        step = self.trajectory.step_length
        direction = None if action is None else self.cpg.delta.T
        u = prior_inputs(self.prior, step, self.prior_dp, command[None], corrections, direction)
        return u[0]

    def reset(self, phase: FloatArray | None, rng: np.random.Generator, command: Any) -> None:
        if self.gait_command is not None:  # an episode starts at its gait's own shifts
            self._use_shifts(self._base[self.gait_index].copy())
            if phase is None:
                phase = self._patterns[self.gait_index] + rng.uniform(0.0, 2.0 * np.pi)
        phase = _draw_phase(self.init_phase, self.n, rng) if phase is None else phase
        if self.prior is None:
            self.cpg.set_inputs(self.u_reset, validate=False)
        else:
            u = self._prior_inputs(command, None)
            u[self.cpg.input_slices["R"]] = 1.0
            self.cpg.set_inputs(u, validate=False)
        self.cpg.reset(phase)

    def features(self) -> FloatArray:
        out = foot_features(self.cpg.state[0], self.feature_scale, self.steers)
        if self.gait_command is None:
            return out
        return np.concatenate([out, np.eye(len(self._base))[self.gait_index]])

    def targets(self, action: FloatArray, command: Any) -> FloatArray:
        a = np.minimum(np.maximum(action, -1.0), 1.0)
        if self.prior is None:
            self.cpg.set_inputs(self.u0 + a @ self.U, validate=False)
        else:
            self.cpg.set_inputs(self._prior_inputs(command, a), validate=False)
        states = self.cpg.rollout_states(self.frame_skip)
        if self.prior is not None:
            self.cpg.wrap_offsets()
        n = self.n
        direction = states[..., 2 * n : 3 * n] if self.steers else None
        feet = self.trajectory.targets(states[..., n : 2 * n], states[..., :n], self.legs.hip,
                                       direction)  # fmt: skip
        q, _ = self.legs.ik(feet)
        self.commands[:, self.servos] = q.reshape(self.frame_skip, -1)
        if self.residual is not None:
            self.commands[:, self.servos] += self.residual * a
        return self.commands.copy()

    def phase(self) -> FloatArray:
        return self.cpg.state[0][: self.n]


def _load_contract(directory: Path) -> dict[str, Any]:
    path = directory / CONTRACT_FILE
    if not path.is_file():
        raise DeployError(f"no {CONTRACT_FILE} in {directory} (python -m agents.export writes it)")
    try:
        contract: dict[str, Any] = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise DeployError(f"{path} is not a readable JSON file: {error}") from None
    if not isinstance(contract, dict) or contract.get("format") != FORMAT:
        raise DeployError(f"{path} is not a {FORMAT} (its 'format' is missing or different)")
    got = contract.get("format_version")
    if got != FORMAT_VERSION:
        raise DeployError(
            f"{path} has format_version {got!r}; this cpg-env reads version {FORMAT_VERSION}"
        )
    return contract


class Controller:
    """An exported policy and its CPG layer, run on a robot's observations.

    Args:
        directory: what ``python -m agents.export`` wrote (``deploy.json``, ``policy.onnx``).
        model_file: the robot's MuJoCo model file, checked against the contract's sha256
            (optional: a real robot has none).
        providers: onnxruntime's execution providers (default: the CPU).

    Each call of :meth:`step` is one control step: ``robot_obs`` is the robot's part of the
    observation (``observation.robot_size`` values, the layout of the contract's ``source:
    "robot"`` blocks); the result is ``(frame_skip, nu)``, the target of every physics step
    in actuator order. :meth:`reset` starts an episode (the CPG's phases drawn by the env's rule
    from ``seed``, or given). ``observation`` and ``action`` hold the last step's network input
    and output. A layer exported with a gait command (``gaits``) starts in the gait it ran at
    export; :meth:`set_gait` switches it, as the env's ``set_gait``, and the observation's
    one-hot follows.

    A mismatch (an unknown contract version, a changed model or policy file, an observation of
    the wrong size, a non-finite one) raises :class:`DeployError` with one line.
    """

    def __init__(
        self,
        directory: str | Path,
        *,
        model_file: str | Path | None = None,
        providers: list[str] | None = None,
    ) -> None:
        self.directory = Path(directory)
        self.contract = contract = _load_contract(self.directory)
        robot = contract["robot"]
        if model_file is not None:
            got = _sha256(Path(model_file))
            if got != robot["model"]["sha256"]:
                raise DeployError(
                    f"model file {model_file} has sha256 {got[:12]}..., the contract's "
                    f"{robot['model']['file']} has {robot['model']['sha256'][:12]}...: the "
                    "policy was trained on another model"
                )
        self.frame_skip = int(robot["frame_skip"])
        self.nu = len(robot["actuators"])
        obs = contract["observation"]
        self.observation_size, self.robot_size = int(obs["size"]), int(obs["robot_size"])
        command = obs["command"]
        self._command = None if command is None else slice(command["start"], command["start"] + 3)
        layer = contract["layer"]
        kind = layer.get("kind")
        if kind == "raw":
            self.layer: Any = _Raw(layer, self.frame_skip)
        elif kind == "joint_cpg":
            self.layer = _JointCPG(layer, self.frame_skip)
        elif kind == "foot_cpg":
            self.layer = _FootCPG(layer, self.frame_skip, self.nu)
        else:
            raise DeployError(f"layer kind must be one of {', '.join(LAYER_KINDS)}, got {kind!r}")
        self._session = self._open_policy(contract["policy"], providers)
        self.observation = np.zeros(self.observation_size)
        self.action = np.zeros(int(contract["action"]["size"]))
        self._pending: tuple[FloatArray | None, np.random.Generator] | None = None
        self.reset()

    def _open_policy(self, policy: dict[str, Any], providers: list[str] | None) -> Any:
        import onnxruntime

        path = self.directory / policy["file"]
        if not path.is_file():
            raise DeployError(f"no {policy['file']} in {self.directory}")
        if _sha256(path) != policy["sha256"]:
            raise DeployError(f"{path} has changed since export (its sha256 is not the contract's)")
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = 1
        session = onnxruntime.InferenceSession(
            str(path), options, providers=providers or ["CPUExecutionProvider"]
        )
        width = session.get_inputs()[0].shape[-1]
        if width != self.observation_size:
            raise DeployError(
                f"{path} takes {width} observation values, the contract says "
                f"{self.observation_size}"
            )
        return session

    def reset(self, *, seed: int | None = None, phase: Any = None) -> None:
        """Start an episode: the CPG restarts at the next :meth:`step` (with that step's
        command, as the env restarts with its reset's), its phases ``phase`` (rad, one per
        oscillator) or drawn by the env's rule from ``seed``."""
        arr = None if phase is None else np.asarray(phase, dtype=np.float64).copy()
        self._pending = (arr, np.random.default_rng(seed))

    def set_gait(self, gait: str) -> None:
        """Command ``gait`` (one of the contract's ``layer.gait_command.gaits``) from the next
        :meth:`step` on, held across resets; a layer without a gait command raises."""
        if getattr(self.layer, "gait_command", None) is None:
            raise DeployError("this contract's layer has no gait command")
        self.layer.set_gait(gait)

    def act(self, observation: FloatArray) -> FloatArray:
        """The network's action ``(k,)`` of a full observation ``(observation.size,)``."""
        batch = np.asarray(observation, dtype=np.float64).reshape(1, -1)
        out = self._session.run([OUTPUT_NAME], {INPUT_NAME: batch})[0]
        return np.asarray(out[0], dtype=np.float64)

    def targets(self, action: FloatArray, command: FloatArray | None = None) -> FloatArray:
        """The CPG layer alone: advance it over one control step with ``action`` (and the
        live ``command``, for a command prior); the ``(frame_skip, nu)`` targets."""
        return np.asarray(self.layer.targets(np.asarray(action, dtype=np.float64), command))

    def step(self, robot_obs: Any) -> FloatArray:
        """One control step: observation, network, CPG layer; the ``(frame_skip, nu)``
        targets of the physics steps until the next call."""
        obs = np.asarray(robot_obs, dtype=np.float64)
        if obs.shape != (self.robot_size,):
            raise DeployError(
                f"robot_obs must have shape ({self.robot_size},) (the contract's robot "
                f"blocks), got {obs.shape}"
            )
        if not np.isfinite(obs).all():
            bad = np.flatnonzero(~np.isfinite(obs)).tolist()
            raise DeployError(f"robot_obs must be finite, got {obs[bad].tolist()} at {bad}")
        command = None if self._command is None else obs[self._command]
        if self._pending is not None:
            phase, rng = self._pending
            self.layer.reset(phase, rng, command)
            self._pending = None
        self.observation = np.concatenate([obs, self.layer.features()])
        self.action = self.act(self.observation)
        return self.targets(self.action, command)
