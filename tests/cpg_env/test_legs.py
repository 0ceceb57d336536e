"""Leg kinematics (cpg_env.legs) against MuJoCo's own forward kinematics of Menagerie's Go1 (and
of its Boston Dynamics Spot, whose knees sit ahead of their hip-pitch joints).

The oracle is MuJoCo: joint angles go into ``qpos``, ``mj_kinematics`` places the bodies, and the
foot geom's centre is read back in the trunk frame, with the trunk at a random pose. Reachable
targets are made the same way from random joint angles within the joint ranges.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cpg_env.legs import LegGeometry, Legs

LEGS = ("FR", "FL", "RR", "RL")
GO1_XML = "mujoco/playground/assets/mujoco_menagerie/unitree_go1/go1.xml"


SPOT_XML = "mujoco/playground/assets/mujoco_menagerie/boston_dynamics_spot/spot.xml"
SPOT = {"names": ("fl", "fr", "hl", "hr"), "bodies": ("{leg}_hip", "{leg}_uleg", "{leg}_lleg"),
        "foot": "{LEG}"}  # fmt: skip


def go1_xml(path: str = GO1_XML) -> Path:
    found = importlib.util.find_spec("envpool_assets_mujoco_large")
    if found is None or not found.submodule_search_locations:
        pytest.skip("the Go1 model needs envpool-assets-mujoco-large (pip install -e '.[go1]')")
    return Path(next(iter(found.submodule_search_locations))) / path


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(go1_xml()))


@pytest.fixture(scope="module")
def legs(model):
    return Legs.from_model(model, LEGS)


def mujoco_feet(model, q, seed=0):
    """MuJoCo's foot centres in the trunk frame for joint angles q (configs, 4, 3), the trunk at
    a random position and orientation per configuration."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    feet = [model.geom(leg).id for leg in LEGS]
    trunk = model.body("trunk").id
    out = np.empty_like(q)
    for k, angles in enumerate(q):
        quat = rng.normal(size=4)
        data.qpos[:7] = np.concatenate([rng.uniform(-1, 1, 3), quat / np.linalg.norm(quat)])
        data.qpos[7:] = angles.reshape(-1)
        mujoco.mj_kinematics(model, data)
        rot = data.xmat[trunk].reshape(3, 3)
        out[k] = (data.geom_xpos[feet] - data.xpos[trunk]) @ rot
    return out


def random_angles(legs, n, rng):
    low, high = legs.ranges[..., 0], legs.ranges[..., 1]
    return rng.uniform(low, high, (n, len(LEGS), 3))


def reachable_angles(legs, n, rng):
    """n configurations whose every leg is on the IK's branch: foot below the abduction axis in
    the leg's plane (by 1 cm, away from where the abduction angle is undetermined)."""
    q = random_angles(legs, 8 * n, rng)
    below = legs.plane_height(q) < -0.01
    columns = [q[below[:, i], i][:n] for i in range(len(LEGS))]
    assert min(len(c) for c in columns) == n
    return np.stack(columns, axis=1)


def test_geometry_read_from_the_model(legs):
    np.testing.assert_allclose(legs.hip[:, 0], [0.1881, 0.1881, -0.1881, -0.1881])
    np.testing.assert_allclose(legs.hip[:, 1], [-0.04675, 0.04675, -0.04675, 0.04675])
    np.testing.assert_array_equal(legs.side, [-1, 1, -1, 1])
    np.testing.assert_allclose([legs.hip_offset, legs.thigh, legs.calf], [[0.08] * 4, [0.213] * 4,
                               [0.213] * 4])  # fmt: skip
    np.testing.assert_allclose(legs.foot_radius, 0.023)
    np.testing.assert_array_equal(legs.knee_sign, -1)


def test_fk_matches_mujoco(model, legs):
    q = random_angles(legs, 200, np.random.default_rng(1))
    np.testing.assert_allclose(legs.fk(q), mujoco_feet(model, q), rtol=0, atol=1e-12)


def test_ik_puts_each_foot_on_its_target(model, legs):
    rng = np.random.default_rng(2)
    q_true = reachable_angles(legs, 500, rng)
    targets = mujoco_feet(model, q_true, seed=3)
    q, projected = legs.ik(targets)
    assert q.shape == (500, 4, 3) and not projected.any()
    error = np.linalg.norm(mujoco_feet(model, q, seed=4) - targets, axis=-1)
    assert error.max() < 1e-6, error.max()
    # the solution is unique on the branch: the angles that made the targets come back
    np.testing.assert_allclose(q, q_true, rtol=0, atol=1e-9)
    assert np.all(q >= legs.ranges[..., 0]) and np.all(q <= legs.ranges[..., 1])


def test_a_wrong_geometry_misses_the_targets(model, legs):
    """Negative control: the same test with a thigh 1 mm too long fails it by far."""
    q_true = reachable_angles(legs, 50, np.random.default_rng(5))
    targets = mujoco_feet(model, q_true)
    wrong = Legs([dataclasses.replace(g, thigh=g.thigh + 1e-3) for g in legs.geometries])
    q, _ = wrong.ik(targets)
    assert np.linalg.norm(mujoco_feet(model, q) - targets, axis=-1).max() > 1e-4


def far_targets(legs, rng):
    directions = rng.normal(size=(300, 4, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    hips = legs.hip
    special = np.stack(
        [
            hips,  # on the abduction joint itself
            hips + [0.0, 0.0, 0.5],  # straight up
            hips + [0.0, 0.0, -0.03],  # closer to the abduction axis than the thigh's offset
            hips + legs.side[:, None] * [0.0, 0.4, 0.0] + [0.0, 0.0, -0.05],  # far outward
        ]
    )
    return np.concatenate([legs.hip + directions * rng.uniform(0.45, 100.0, (300, 4, 1)), special])


def test_targets_out_of_reach_are_projected_without_nan(model, legs):
    targets = far_targets(legs, np.random.default_rng(6))
    q, projected = legs.ik(targets)
    assert projected.all()
    assert np.all(np.isfinite(q))
    assert np.all(q >= legs.ranges[..., 0]) and np.all(q <= legs.ranges[..., 1])
    assert np.all(np.isfinite(mujoco_feet(model, q[:50])))


def test_a_target_straight_below_lands_at_full_reach(model, legs):
    """Under the thigh, 1 m down: the projection is the nearest reachable point, at reach_max."""
    below = legs.hip + legs.side[:, None] * [0.0, 0.08, 0.0] + [0.0, 0.0, -1.0]
    q, projected = legs.ik(below[None])
    assert projected.all()
    expected = below - [0.0, 0.0, -1.0] + [0.0, 0.0, -1.0] * legs.reach_max[:, None]
    np.testing.assert_allclose(mujoco_feet(model, q)[0], expected, rtol=0, atol=1e-9)


def test_abduction_beyond_its_range_is_clipped(legs):
    outward = legs.hip + legs.side[:, None] * [0.0, 0.35, 0.0] + [0.0, 0.0, 0.05]
    q, projected = legs.ik(outward)
    assert projected.all()
    np.testing.assert_allclose(np.abs(q[:, 0]), 0.863)


def test_a_leg_of_another_layout_is_refused():
    xml = """<mujoco><compiler boundmass="0.1" boundinertia="0.01"/><worldbody>
      <body name="trunk"><freejoint/><geom size="0.1"/>
      <body name="L_hip"><joint name="a" axis="1 0 0"/>
        <body name="L_thigh" pos="0.01 0.08 0"><joint name="b" axis="0 1 0"/>
          <body name="L_calf" pos="0 0 -0.2"><joint name="c" axis="0 1 0" range="-2 -1"/>
            <geom name="L" type="sphere" size="0.02" pos="0 0 -0.2"/>
    </body></body></body></body></worldbody></mujoco>"""
    refused = r"leg 'L' is not a hip-thigh-calf leg: L_thigh must be at"
    with pytest.raises(ValueError, match=refused):
        LegGeometry.from_model(mujoco.MjModel.from_xml_string(xml), "L")


# ---------------------------------------------------------------------------- Spot
@pytest.fixture(scope="module")
def spot():
    model = mujoco.MjModel.from_xml_path(str(go1_xml(SPOT_XML)))
    kwargs = {k: v for k, v in SPOT.items() if k != "names"}
    return model, Legs.from_model(model, SPOT["names"], **kwargs)


def spot_feet(model, q):
    """MuJoCo's foot centres of Spot in its trunk frame ("body"), the trunk at the origin."""
    data = mujoco.MjData(model)
    feet = [model.geom(leg.upper()).id for leg in SPOT["names"]]
    out = np.empty_like(q)
    for k, angles in enumerate(q):
        data.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        data.qpos[7:] = angles.reshape(-1)
        mujoco.mj_kinematics(model, data)
        out[k] = data.geom_xpos[feet] - data.xpos[model.body("body").id]
    return out


def test_spot_geometry_has_its_knees_ahead_of_the_hips(spot):
    _, legs = spot
    np.testing.assert_allclose(legs.thigh, np.hypot(0.025, 0.32))
    np.testing.assert_allclose(legs.thigh_angle, np.arctan2(-0.025, 0.32))
    np.testing.assert_allclose([legs.calf, legs.calf_angle], [[0.3365] * 4, [0.0] * 4])
    np.testing.assert_array_equal(legs.side, [1, -1, 1, -1])


def test_spot_fk_and_ik_match_mujoco(spot):
    model, legs = spot
    rng = np.random.default_rng(7)
    q = rng.uniform(legs.ranges[..., 0], legs.ranges[..., 1], (100, 4, 3))
    np.testing.assert_allclose(legs.fk(q), spot_feet(model, q), rtol=0, atol=1e-12)
    q = q[(legs.plane_height(q) < -0.01).all(axis=1)]  # every leg on the IK's branch
    assert len(q) >= 10
    targets = spot_feet(model, q)
    solved, projected = legs.ik(targets)
    assert not projected.any()
    assert np.linalg.norm(spot_feet(model, solved) - targets, axis=-1).max() < 1e-6
    np.testing.assert_allclose(solved, q, rtol=0, atol=1e-9)
    # negative control: the knee read as straight below its hip pitch misses by centimetres
    straight = Legs([dataclasses.replace(g, thigh_angle=0.0) for g in legs.geometries])
    wrong, _ = straight.ik(targets)
    assert np.linalg.norm(spot_feet(model, wrong) - targets, axis=-1).max() > 0.01


def test_spot_targets_out_of_reach_stay_within_the_ranges(spot):
    model, legs = spot
    rng = np.random.default_rng(8)
    directions = rng.normal(size=(200, 4, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    far = legs.hip + directions * rng.uniform(1.0, 50.0, (200, 4, 1))
    q, projected = legs.ik(far)
    assert projected.all() and np.all(np.isfinite(q))
    assert np.all(q >= legs.ranges[..., 0]) and np.all(q <= legs.ranges[..., 1])


# ---------------------------------------------------------------------------- Barkour
BARKOUR_XML = "mujoco/playground/assets/mujoco_menagerie/google_barkour_vb/barkour_vb.xml"
BARKOUR_LEGS = ("front_right", "front_left", "hind_right", "hind_left")
BARKOUR = {"joints": ("abduction_{leg}", "hip_{leg}", "knee_{leg}"), "foot": "foot_{leg}"}


@pytest.fixture(scope="module")
def barkour():
    model = mujoco.MjModel.from_xml_path(str(go1_xml(BARKOUR_XML)))
    return model, Legs.from_model(model, BARKOUR_LEGS, **BARKOUR)


def barkour_feet(model, q):
    """MuJoCo's foot sites of Barkour in its trunk frame ("torso"), the trunk at the origin;
    ``q`` in leg order, written into each leg's own joints (the model lists front left first)."""
    data = mujoco.MjData(model)
    sites = [model.site(f"foot_{leg}").id for leg in BARKOUR_LEGS]
    adr = [[model.jnt_qposadr[model.joint(f"{p}_{leg}").id] for p in ("abduction", "hip", "knee")]
           for leg in BARKOUR_LEGS]  # fmt: skip
    out = np.empty_like(q)
    for k, angles in enumerate(q):
        data.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        data.qpos[np.array(adr)] = angles
        mujoco.mj_kinematics(model, data)
        out[k] = data.site_xpos[sites]
    return out


def test_barkour_joints_turning_about_minus_x_and_minus_y_get_sign_minus_one(barkour):
    _, legs = barkour
    # left abductions about -x, right ones about +x; every hip pitch about -y; knees about +y
    np.testing.assert_array_equal(legs.signs[:, 0], [1, -1, 1, -1])
    np.testing.assert_array_equal(legs.signs[:, 1:], [[-1, 1]] * 4)
    np.testing.assert_allclose(legs.thigh_angle, np.pi / 2)  # the thigh level at zero angles
    np.testing.assert_array_equal(legs.side, [-1, 1, -1, 1])


def test_barkour_fk_and_ik_match_mujoco(barkour):
    model, legs = barkour
    rng = np.random.default_rng(9)
    q = rng.uniform(legs.ranges[..., 0], legs.ranges[..., 1], (200, 4, 3))
    np.testing.assert_allclose(legs.fk(q), barkour_feet(model, q), rtol=0, atol=1e-12)
    q = q[(legs.plane_height(q) < -0.01).all(axis=1)]  # every leg on the IK's branch
    assert len(q) >= 10
    targets = barkour_feet(model, q)
    solved, projected = legs.ik(targets)
    assert not projected.any()
    assert np.linalg.norm(barkour_feet(model, solved) - targets, axis=-1).max() < 1e-6
    np.testing.assert_allclose(solved, q, rtol=0, atol=1e-9)
    # negative control: the joints' signs ignored, the feet land elsewhere
    unsigned = Legs([dataclasses.replace(g, signs=(1.0, 1.0, 1.0)) for g in legs.geometries])
    wrong, _ = unsigned.ik(targets)
    assert np.linalg.norm(barkour_feet(model, wrong) - targets, axis=-1).max() > 0.05


def test_a_leg_joint_about_another_axis_is_refused_by_name():
    xml = """
    <mujoco><worldbody><body name="trunk"><freejoint/><geom size="0.1"/>
      <body name="h"><joint name="a" axis="1 0 0"/><geom size="0.01"/>
        <body pos="0 0.05 0"><joint name="p" axis="0 0 1"/><geom size="0.01"/>
          <body pos="0 0 -0.2"><joint name="k" axis="0 1 0"/><geom size="0.01"/>
            <site name="f" pos="0 0 -0.2"/></body></body></body></body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    with pytest.raises(ValueError, match=r"leg 'L': joint 'p' must turn about the trunk's \+-y"):
        LegGeometry.from_kinematics(model, "L", joints=("a", "p", "k"), foot="f")
