"""Kinematics of hip-thigh-calf legs (the Go1's, the A1's, Spot's): geometry read from a MuJoCo
model, analytic inverse kinematics batched over legs and time, and forward kinematics.

Pure NumPy (MuJoCo is only read, in :meth:`LegGeometry.from_model`). A leg has an abduction
joint about the trunk's x axis, then a hip-pitch and a knee joint about y; every position here
is in the trunk frame (x forward, y left, z up), in metres, angles in rad. Derivation and the
projection of out-of-reach targets: docs/foot_space.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["IKResult", "LegGeometry", "Legs"]

FloatArray: TypeAlias = NDArray[np.float64]
BoolArray: TypeAlias = NDArray[np.bool_]

TWO_PI = 2.0 * np.pi
# How far (m) a body offset that the IK assumes zero may be from zero in a model.
_ZERO = 1e-9


class IKResult(NamedTuple):
    """Joint angles ``(..., legs, 3)`` (abduction, hip pitch, knee; rad, within their ranges)
    and ``projected`` ``(..., legs)``: True where the target was out of reach and the angles
    reach its projection onto the workspace instead."""

    q: FloatArray
    projected: BoolArray


@dataclass(frozen=True)
class LegGeometry:
    """One leg: where its hip is, its link lengths and its joint ranges.

    Attributes:
        name: the leg's name (the Go1's FR, FL, RR, RL).
        hip: position of the abduction joint in the trunk frame, (3,), m.
        hip_offset: distance from the abduction axis to the thigh's plane, m (> 0).
        side: +1 for a left leg (the thigh lies at +y of its hip), -1 for a right one.
        thigh: hip-pitch joint to knee joint, m (the length of the link vector).
        calf: knee joint to the foot's centre, m.
        foot_radius: radius of the foot sphere, m (the sole is this far below the centre).
        ranges: ``(3, 2)`` joint ranges (low, high) in rad: abduction, hip pitch, knee. The
            knee range lies on one side of zero; its sign is the side the knee bends to.
        joints: names of the abduction, hip-pitch and knee joints (empty if not from a model).
        thigh_angle, calf_angle: the direction of the thigh's and the calf's link vector at zero
            joint angles, rad about y from straight down (0 for the Go1's, whose knee and foot
            lie straight below the joint before them; Spot's knee sits 2.5 cm ahead of its
            hip-pitch joint: -0.078). A link at angle ``a`` points along ``(-sin a, -cos a)``
            in the leg's plane ``(x, z)``.
        signs: per joint, +1 where the model's joint turns about the trunk's +x (abduction)
            or +y (hip pitch, knee) and -1 where about -x or -y (Barkour's left abductions and
            its hip pitches): the model's angle is ``signs * `` the angle the formulas use.
    """

    name: str
    hip: FloatArray
    hip_offset: float
    side: float
    thigh: float
    calf: float
    foot_radius: float
    ranges: FloatArray
    joints: tuple[str, ...] = ()
    thigh_angle: float = 0.0
    calf_angle: float = 0.0
    signs: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @classmethod
    def from_model(
        cls,
        model: Any,
        leg: str,
        *,
        bodies: tuple[str, str, str] = ("{leg}_hip", "{leg}_thigh", "{leg}_calf"),
        foot: str = "{leg}",
    ) -> LegGeometry:
        """Read a leg from a compiled MuJoCo model (``mujoco.MjModel``).

        The hip body's parent is the trunk; each of the three bodies carries one hinge at its
        origin (abduction about x, pitch and knee about y) and no rotation of its own; the thigh
        sits at ``(0, +-hip_offset, 0)`` of the hip, the calf at ``(x, 0, z)`` of the thigh
        (``z < 0``) and the foot geom (a sphere) at ``(x, 0, z)`` of the calf. That is
        Menagerie's Go1 and A1 (``x = 0``) and Spot; any other layout is refused by name.

        Args:
            model: the model.
            leg: the leg's name, substituted for ``{leg}`` in ``bodies`` and ``foot`` (and
                upper-cased for ``{LEG}``: Spot's ``fl_uleg`` ends in the foot ``FL``).
            bodies: names of the hip, thigh and calf bodies.
            foot: name of the foot geom.
        """
        hip, thigh, calf = (model.body(b.format(leg=leg, LEG=leg.upper())) for b in bodies)
        geom = model.geom(foot.format(leg=leg, LEG=leg.upper()))
        cls._check_layout(model, leg, (hip, thigh, calf), geom)
        joints = [int(model.body_jntadr[body.id]) for body in (hip, thigh, calf)]
        ranges = np.array(model.jnt_range[joints], dtype=float)
        ranges[~model.jnt_limited[joints].astype(bool)] = (-np.pi, np.pi)
        y = float(model.body_pos[thigh.id][1])
        knee_x, _, knee_z = (float(v) for v in model.body_pos[calf.id])
        foot_x, _, foot_z = (float(v) for v in model.geom_pos[geom.id])
        return cls(
            name=leg,
            hip=np.array(model.body_pos[hip.id], dtype=float),
            hip_offset=abs(y),
            side=float(np.sign(y)),
            thigh=float(np.hypot(knee_x, knee_z)),
            calf=float(np.hypot(foot_x, foot_z)),
            foot_radius=float(model.geom_size[geom.id][0]),
            ranges=ranges,
            joints=tuple(model.joint(j).name for j in joints),
            thigh_angle=float(np.arctan2(-knee_x, -knee_z)),
            calf_angle=float(np.arctan2(-foot_x, -foot_z)),
        )

    @classmethod
    def from_kinematics(
        cls,
        model: Any,
        leg: str,
        *,
        joints: tuple[str, str, str],
        foot: str,
        foot_radius: float = 0.0,
    ) -> LegGeometry:
        """Read a leg from MuJoCo's kinematics at zero joint angles, for models whose leg bodies
        are rotated (Google's Barkour vb): the joints' anchors and axes and the foot site's
        position in the frame of the abduction joint's parent body (the trunk).

        The abduction axis must be the trunk's +-x, the hip pitch's and the knee's +-y (a
        joint about -x or -y gets sign -1), and the hip-pitch joint must lie level with the
        abduction axis (its offset along x and y is allowed: along x it moves the hip, along y
        it is part of ``hip_offset``, as are the knee's and foot's offsets along y).

        Args:
            model: the model.
            leg: the leg's name.
            joints: names of the abduction, hip-pitch and knee joints.
            foot: name of the site at the foot's centre (or sole, with ``foot_radius`` 0).
            foot_radius: the foot's radius, m.
        """
        import mujoco  # only here: the rest of the module is NumPy

        ids = [model.joint(name).id for name in joints]
        data = mujoco.MjData(model)
        for j in ids:
            if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                raise ValueError(f"leg {leg!r}: joint {model.joint(j).name!r} must be a hinge")
            data.qpos[model.jnt_qposadr[j]] = 0.0
        mujoco.mj_kinematics(model, data)
        trunk = int(model.body_parentid[model.jnt_bodyid[ids[0]]])
        rot, origin = data.xmat[trunk].reshape(3, 3), data.xpos[trunk]
        anchors = [rot.T @ (data.xanchor[j] - origin) for j in ids]
        axes = [rot.T @ data.xaxis[j] for j in ids]
        tip = rot.T @ (data.site_xpos[model.site(foot).id] - origin)
        signs = []
        for j, axis, k in zip(ids, axes, (0, 1, 1), strict=True):
            if abs(abs(axis[k]) - 1.0) > _ZERO:
                raise ValueError(
                    f"leg {leg!r}: joint {model.joint(j).name!r} must turn about the trunk's "
                    f"+-{'xy'[k]} axis, got {np.round(axis, 6).tolist()}"
                )
            signs.append(float(np.sign(axis[k])))
        hip_pitch, knee, tip_rel = (
            anchors[1] - anchors[0],
            anchors[2] - anchors[1],
            tip - anchors[2],
        )
        if abs(hip_pitch[2]) > _ZERO:
            raise ValueError(
                f"leg {leg!r}: the hip-pitch joint must lie level with the abduction axis, got "
                f"{hip_pitch[2]:.6g} m above it"
            )
        y = float(hip_pitch[1] + knee[1] + tip_rel[1])
        ranges = np.array(model.jnt_range[ids], dtype=float)
        ranges[~model.jnt_limited[ids].astype(bool)] = (-np.pi, np.pi)
        return cls(
            name=leg,
            hip=anchors[0] + np.array([hip_pitch[0], 0.0, 0.0]),
            hip_offset=abs(y),
            side=float(np.sign(y)),
            thigh=float(np.hypot(knee[0], knee[2])),
            calf=float(np.hypot(tip_rel[0], tip_rel[2])),
            foot_radius=float(foot_radius),
            ranges=ranges,
            joints=tuple(joints),
            thigh_angle=float(np.arctan2(-knee[0], -knee[2])),
            calf_angle=float(np.arctan2(-tip_rel[0], -tip_rel[2])),
            signs=(signs[0], signs[1], signs[2]),
        )

    @staticmethod
    def _check_layout(model: Any, leg: str, bodies: Sequence[Any], geom: Any) -> None:
        hip, thigh, calf = bodies
        axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0))
        problems = []
        for body, axis in zip(bodies, axes, strict=True):
            j = int(model.body_jntadr[body.id])
            if model.body_jntnum[body.id] != 1 or model.jnt_type[j] != 3:  # mjJNT_HINGE
                problems.append(f"body {body.name!r} must have one hinge joint")
                continue
            if not np.allclose(model.jnt_axis[j], axis) or np.abs(model.jnt_pos[j]).max() > _ZERO:
                problems.append(
                    f"joint of {body.name!r} must be at the body's origin about {axis}, got "
                    f"pos {model.jnt_pos[j].tolist()} axis {model.jnt_axis[j].tolist()}"
                )
            if not np.allclose(model.body_quat[body.id], (1.0, 0.0, 0.0, 0.0)):
                problems.append(f"body {body.name!r} must not be rotated")
        expected = {
            thigh.name: (model.body_pos[thigh.id], (0, 2), "(0, +-hip_offset, 0)"),
            calf.name: (model.body_pos[calf.id], (1,), "(x, 0, z) with z < 0"),
            f"geom {geom.name}": (model.geom_pos[geom.id], (1,), "(x, 0, z) with z < 0"),
        }
        for what, (pos, zeros, shape) in expected.items():
            below = len(zeros) == 2 or pos[2] < 0.0
            if np.abs(pos[list(zeros)]).max() > _ZERO or not below:
                problems.append(f"{what} must be at {shape}, got {pos.tolist()}")
        if model.body_parentid[thigh.id] != hip.id or model.body_parentid[calf.id] != thigh.id:
            problems.append("the bodies must be a chain hip -> thigh -> calf")
        if model.geom_bodyid[geom.id] != calf.id or model.geom_type[geom.id] != 2:  # sphere
            problems.append(f"foot geom {geom.name!r} must be a sphere of the calf")
        if problems:
            raise ValueError(f"leg {leg!r} is not a hip-thigh-calf leg: {'; '.join(problems)}")


class Legs:
    """Several :class:`LegGeometry` stepped together: IK and FK as array operations.

    Every method takes arrays with any leading shape followed by ``(legs, 3)`` (positions or
    joint angles, in leg order), so a whole env step of targets (substeps x legs) is one call.

    Args:
        legs: the legs' geometries, in order.

    Example:
        >>> leg = LegGeometry("FL", np.array([0.19, 0.05, 0.0]), 0.08, 1.0, 0.213, 0.213,
        ...                   0.023, np.array([[-0.86, 0.86], [-0.69, 4.5], [-2.8, -0.89]]))
        >>> legs = Legs([leg])
        >>> q, projected = legs.ik(np.array([[0.19, 0.13, -0.30]]))  # under its thigh
        >>> np.round(q, 4), projected
        (array([[ 0.    ,  0.7895, -1.5789]]), array([False]))
        >>> bool(np.abs(legs.fk(q) - [0.19, 0.13, -0.30]).max() < 1e-12)
        True
    """

    def __init__(self, legs: Sequence[LegGeometry]) -> None:
        if not legs:
            raise ValueError("legs must name at least one LegGeometry, got none")
        self.geometries = tuple(legs)
        self.names = tuple(leg.name for leg in legs)
        self.hip = np.array([leg.hip for leg in legs], dtype=float)
        self.hip_offset = np.array([leg.hip_offset for leg in legs])
        self.side = np.array([leg.side for leg in legs])
        self.thigh = l2 = np.array([leg.thigh for leg in legs])
        self.calf = l3 = np.array([leg.calf for leg in legs])
        self.foot_radius = np.array([leg.foot_radius for leg in legs])
        self.ranges = np.array([leg.ranges for leg in legs], dtype=float)  # (legs, 3, 2)
        self.signs = np.array([leg.signs for leg in legs], dtype=float)  # (legs, 3)
        self._signed = bool(np.any(self.signs != 1.0))
        # The formulas below are the Go1's, on "effective" angles that measure each link from
        # straight down: e2 = q2 + thigh_angle, e3 = q3 + calf_angle - thigh_angle (all zero
        # shifts for the Go1, so its angles are exactly the joints').
        self.thigh_angle = np.array([leg.thigh_angle for leg in legs], dtype=float)
        self.calf_angle = np.array([leg.calf_angle for leg in legs], dtype=float)
        self._shift = np.stack(
            [np.zeros(len(legs)), self.thigh_angle, self.calf_angle - self.thigh_angle], axis=1
        )  # (legs, 3): effective = joint + shift
        self._shifted = bool(np.any(self._shift)) or self._signed
        self._check()
        knee = self._eff_ranges[:, 2]
        self.knee_sign = np.where(knee[:, 1] <= 0.0, -1.0, 1.0)
        bend = np.sort(np.abs(knee), axis=1)  # |knee| range, (legs, 2)
        # Hip-to-foot distance in the leg's plane, by the law of cosines; it falls as |knee|
        # grows, so the least bend gives the longest reach.
        self.reach_min = np.sqrt(l2**2 + l3**2 + 2 * l2 * l3 * np.cos(bend[:, 1]))
        self.reach_max = np.sqrt(l2**2 + l3**2 + 2 * l2 * l3 * np.cos(bend[:, 0]))
        self._offset_y = self.side * self.hip_offset  # thigh plane's y in the abducted frame
        self._l2l3_2 = 2.0 * l2 * l3
        self._l2_l3_sq = l2**2 + l3**2

    def _check(self) -> None:
        lengths = np.concatenate([self.hip_offset, self.thigh, self.calf])
        if not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
            raise ValueError(f"hip_offset, thigh and calf must be > 0, got {lengths.tolist()}")
        if not np.all(np.abs(self.signs) == 1.0):
            raise ValueError(f"signs must be +1 or -1, got {self.signs.tolist()}")
        if not np.all(np.abs(self.side) == 1.0):
            raise ValueError(f"side must be +1 (left) or -1 (right), got {self.side.tolist()}")
        if self.ranges.shape[1:] != (3, 2) or np.any(self.ranges[..., 1] < self.ranges[..., 0]):
            raise ValueError(f"ranges must be (3, 2) with low <= high, got {self.ranges.tolist()}")
        signed = self.ranges
        if self._signed:  # a joint about -x or -y: its range turned over
            signed = np.sort(self.ranges * self.signs[..., None], axis=-1)
        self._eff_ranges = signed + self._shift[..., None]
        knee = self._eff_ranges[:, 2]  # the knee's angle between the two links
        if np.any((knee[:, 0] < 0) & (knee[:, 1] > 0)) or np.any(np.abs(knee) > np.pi):
            raise ValueError(
                "each knee range (the angle between the links) must lie within [-pi, 0] or "
                f"[0, pi], got {knee.tolist()}"
            )
        if np.any(self.ranges[:, 1, 1] - self.ranges[:, 1, 0] >= TWO_PI):
            raise ValueError("each hip-pitch range must be narrower than 2 pi")

    @classmethod
    def from_model(cls, model: Any, names: Sequence[str], **kwargs: Any) -> Legs:
        """The legs ``names`` of a MuJoCo model, as :meth:`LegGeometry.from_model` reads them;
        with ``joints`` (the formats of the three joint names, ``{leg}`` the leg's name) and
        ``foot`` (a site's name format), as :meth:`LegGeometry.from_kinematics` reads them."""
        if "joints" not in kwargs:
            return cls([LegGeometry.from_model(model, name, **kwargs) for name in names])
        joints, foot = kwargs.pop("joints"), kwargs.pop("foot")
        return cls([
            LegGeometry.from_kinematics(
                model, name, joints=tuple(j.format(leg=name) for j in joints),
                foot=foot.format(leg=name), **kwargs,
            )
            for name in names
        ])  # fmt: skip

    def fk(self, q: ArrayLike) -> FloatArray:
        """Foot centres ``(..., legs, 3)`` in the trunk frame of joint angles ``(..., legs, 3)``."""
        q = np.asarray(q, dtype=float)
        if self._signed:
            q = q * self.signs
        q1, q2, q3 = q[..., 0], q[..., 1] + self._shift[:, 1], q[..., 2] + self._shift[:, 2]
        x = -self.thigh * np.sin(q2) - self.calf * np.sin(q2 + q3)
        z = -self.thigh * np.cos(q2) - self.calf * np.cos(q2 + q3)
        c, s = np.cos(q1), np.sin(q1)
        y0 = self._offset_y
        return self.hip + np.stack([x, c * y0 - s * z, s * y0 + c * z], axis=-1)

    def ik(self, target: ArrayLike) -> IKResult:
        """Joint angles that put each foot centre on its target (trunk frame, m).

        The solution has the foot below the abduction axis in the leg's own plane (the Go1's
        stance; the other root points the leg up) and the knee bent to the side of its range.
        A target out of reach is projected: first onto the leg's plane (the abduction angle
        clipped to its range, or the target closer to the abduction axis than ``hip_offset``),
        then radially onto the reachable annulus ``[reach_min, reach_max]`` of that plane
        (the knee's range), and last the hip pitch clipped to its range. Targets must be
        finite; the angles are then finite and within their ranges.
        """
        p = np.asarray(target, dtype=float) - self.hip
        px, py, pz = p[..., 0], p[..., 1], p[..., 2]
        y0, low, high = self._offset_y, self._eff_ranges[..., 0], self._eff_ranges[..., 1]

        # Abduction: rotating the thigh's plane offset (y0, z') by q1 about x gives (py, pz).
        plane_sq = py * py + pz * pz - y0 * y0
        projected = plane_sq < 0.0
        q1 = np.arctan2(pz, py) - np.arctan2(-np.sqrt(np.maximum(plane_sq, 0.0)), y0)
        q1 = np.remainder(q1 + np.pi, TWO_PI) - np.pi
        projected |= (q1 < low[:, 0]) | (q1 > high[:, 0])
        q1 = np.minimum(np.maximum(q1, low[:, 0]), high[:, 0])
        # The target in the abducted frame; its y' (= y0 when in reach) is dropped.
        c, s = np.cos(q1), np.sin(q1)
        z = c * pz - s * py

        # Knee from the law of cosines, on a distance clipped to the reachable annulus.
        dist = np.hypot(px, z)
        reach = np.minimum(np.maximum(dist, self.reach_min), self.reach_max)
        projected |= reach != dist
        scale = np.divide(reach, dist, out=np.ones_like(dist), where=dist > 0.0)
        x = px * scale
        z = np.where(dist > 0.0, z * scale, -reach)
        cos_knee = (reach * reach - self._l2_l3_sq) / self._l2l3_2
        q3 = self.knee_sign * np.arccos(np.minimum(np.maximum(cos_knee, -1.0), 1.0))
        q3 = np.minimum(np.maximum(q3, low[:, 2]), high[:, 2])

        # Hip pitch: the direction to the foot less the knee's angle at the hip, wrapped into
        # [low, low + 2 pi) and, outside the range, clipped to its nearer end.
        q2 = np.arctan2(-x, -z) - np.arctan2(
            self.calf * np.sin(q3), self.thigh + self.calf * np.cos(q3)
        )
        q2 = low[:, 1] + np.remainder(q2 - low[:, 1], TWO_PI)
        above = q2 > high[:, 1]
        projected |= above
        nearer_low = (q2 - high[:, 1]) > (low[:, 1] + TWO_PI - q2)
        q2 = np.where(above, np.where(nearer_low, low[:, 1], high[:, 1]), q2)
        q = np.empty((*q1.shape, 3))  # filled by column: a third of np.stack's cost here
        q[..., 0], q[..., 1], q[..., 2] = q1, q2, q3
        if self._shifted:  # back to joint angles, within the ranges despite the rounding
            q -= self._shift
            if self._signed:
                q *= self.signs
            q = np.minimum(np.maximum(q, self.ranges[..., 0]), self.ranges[..., 1])
        return IKResult(q, projected)

    def plane_height(self, q: ArrayLike) -> FloatArray:
        """The foot's height below the abduction axis in the leg's plane, ``(..., legs)``, m:
        negative on the branch :meth:`ik` solves for (tests sample targets with it)."""
        q = np.asarray(q, dtype=float)
        q = (q * self.signs if self._signed else q) + self._shift
        return -self.thigh * np.cos(q[..., 1]) - self.calf * np.cos(q[..., 1] + q[..., 2])
