"""The simulation layer: generated object URDFs, the robot interface of both arm modes, frames."""

from __future__ import annotations

import math

import pytest

from kgad import kg
from kgad.design import Design
from kgad.facts import ObjectSpec
from kgad.sim import frames
from kgad.sim.bodies import SceneObject, add_table
from kgad.sim.client import Sim
from kgad.sim.objects import (
    box_inertia,
    cylinder_inertia,
    ellipsoid_inertia,
    jaw_alignment,
    object_urdf,
    yaw_error,
)
from kgad.sim.robots import ARMS, make_robot
from kgad.sim.urdf import gripper_geometry

FACTS = kg.gripper_facts(kg.load_graph(), "cube")

DESIGN = Design(length=0.05, force=20.0, friction=0.6, stroke=0.08)
OBJECTS = [
    ObjectSpec("Cube", "box", (0.08, 0.08, 0.08), 1.5),
    ObjectSpec("Brick", "box", (0.06, 0.03, 0.02), 0.1),  # a new object of a known shape: no code change
    ObjectSpec("Can", "cylinder", (0.05, 0.05, 0.09), 0.3),
    ObjectSpec("Egg", "ellipsoid", (0.055, 0.042, 0.042), 0.054),
    ObjectSpec("Gear", "gear", (0.04, 0.04, 0.02), 0.2, teeth=34, tooth_height=0.0025),
    ObjectSpec("Pinion", "gear", (0.03, 0.03, 0.015), 0.05, teeth=15, tooth_height=0.002),
]


@pytest.fixture
def sim():
    s = Sim()
    add_table(s)
    yield s
    s.close()


@pytest.mark.parametrize("spec", OBJECTS, ids=lambda s: s.id)
def test_object_urdf_loads_with_mass_inertia_and_extent(sim, spec):
    obj = SceneObject(sim, spec)
    uid = obj.spawn(0.55, 0.0, 0.0)
    c = sim.client
    info = c.getDynamicsInfo(uid, -1)
    assert info[0] == pytest.approx(spec.mass)
    sx, sy, sz = spec.size
    if spec.shape == "box":
        expected = box_inertia(spec.mass, sx, sy, sz)
    elif spec.shape == "ellipsoid":
        expected = ellipsoid_inertia(spec.mass, sx / 2, sy / 2, sz / 2)
    elif spec.shape == "cylinder":
        expected = cylinder_inertia(spec.mass, sx / 2, sz)
    else:
        expected = cylinder_inertia(spec.mass, sx / 2 - spec.tooth_height / 2, sz)
    assert info[2] == pytest.approx(expected, rel=1e-4)
    shapes = c.getCollisionShapeData(uid, -1)
    if spec.shape == "gear":  # root cylinder + teeth whose outer faces lie on the tip circle
        tip = sx / 2
        length, radius = shapes[0][3][:2]  # PyBullet reports a cylinder as (length, radius)
        assert length == pytest.approx(sz) and radius == pytest.approx(tip - spec.tooth_height)
        for tooth in shapes[1:]:
            radial, centre = tooth[3][0], math.hypot(*tooth[5][:2])
            assert centre + radial / 2 == pytest.approx(tip, abs=1e-6)
    else:
        lo, hi = c.getAABB(uid)
        extents = [h - low for h, low in zip(hi, lo, strict=True)]
        pad = extents[2] - sz  # PyBullet pads AABBs by a contact margin, the same on each axis
        assert 0 <= pad < 0.015
        for axis, size in enumerate(spec.size):
            assert extents[axis] - pad == pytest.approx(size, abs=5e-4)
    shapes = obj.collision_shapes()
    assert shapes == (spec.teeth + 1 if spec.shape == "gear" else 1)
    # it rests where it was put
    sim.step(120)
    pos, rpy = obj.pose()
    assert pos[2] == pytest.approx(obj.rest_z, abs=2e-3)
    assert abs(rpy[0]) < 0.02 and abs(rpy[1]) < 0.02


def test_unknown_shape_is_rejected():
    with pytest.raises(ValueError, match="box, cylinder, ellipsoid, gear"):
        object_urdf(ObjectSpec("Blob", "torus", (0.1, 0.1, 0.1), 1.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="teeth"):
        object_urdf(ObjectSpec("Gear", "gear", (0.04, 0.04, 0.02), 0.2))


def test_jaw_alignment_and_yaw_error():
    cube, brick, can, egg, gear, _ = OBJECTS
    assert jaw_alignment(cube) == (math.pi / 2, 0.0)
    assert jaw_alignment(brick) == (math.pi, 0.0)
    assert jaw_alignment(can)[0] == 0.0
    assert jaw_alignment(egg) == (math.pi, 0.0)
    period, phase = jaw_alignment(gear)
    assert period == pytest.approx(2 * math.pi / 34) and phase == pytest.approx(math.pi / 2 % period)
    assert yaw_error(phase + 3 * period + 0.01, period, phase) == pytest.approx(0.01)
    assert yaw_error(phase - 0.02, period, phase) == pytest.approx(-0.02)
    assert yaw_error(1.234, 0.0, 0.0) == 0.0
    assert yaw_error(0.3, math.pi / 2, 0.0) == pytest.approx(0.3)


@pytest.mark.parametrize("arm", ARMS)
def test_robot_interface(sim, arm):
    robot = make_robot(sim, DESIGN, FACTS, arm)
    target = (0.55, 0.02, 0.15)
    for yaw in (0.0, 0.4, -1.2):
        robot.reset_pose(target, yaw)
        pos, orn, vel = robot.tcp_pose()
        assert pos == pytest.approx(target, abs=2e-3)
        assert frames.jaw_yaw(orn) == pytest.approx(yaw, abs=1e-2)
        assert frames.tilt(orn) == pytest.approx(math.pi, abs=1e-2)  # pointing down
        ql, qr, _, _ = robot.finger_state()
        assert ql == qr == pytest.approx(DESIGN.stroke / 2)  # open
    # one control step toward a new goal, interpolated over the substeps
    goal = (0.57, 0.0, 0.13)
    for _ in range(4):
        robot.command(goal, 0.2)
        for k in range(1, 13):
            robot.substep(k / 12)
            sim.client.stepSimulation()
    pos, orn, _ = robot.tcp_pose()
    assert pos == pytest.approx(goal, abs=4e-3)
    assert frames.jaw_yaw(orn) == pytest.approx(0.2, abs=0.02)
    # the coupled fingers close together
    robot.grip(True)
    for _ in range(24):
        robot.substep(1.0)
        sim.client.stepSimulation()
    ql, qr, _, _ = robot.finger_state()
    # each finger travels at the gripper's closing speed: 0.1 s of closing
    travel = DESIGN.stroke / 2 - ql
    assert travel == pytest.approx(FACTS.closing_speed * 24 * sim.timestep, rel=0.1) and abs(ql - qr) < 1e-3
    left, right, fl, fr = robot.contacts(sim["table"])
    assert (left, right, fl, fr) == (False, False, 0.0, 0.0)


def test_unknown_arm(sim):
    with pytest.raises(ValueError, match="allowed: kuka, floating"):
        make_robot(sim, DESIGN, FACTS, "delta")


def test_gripper_geometry_uses_density():
    g = gripper_geometry(DESIGN.replace(finger_density=1000.0), FACTS.pad_thickness)
    assert g["finger_mass"] == pytest.approx(1000.0 * 0.05 * 0.02 * 0.01)


def test_frames_against_pybullet(sim):
    c = sim.client
    for e1, e2 in (((0.1, -0.4, 2.0), (1.0, 0.3, -0.5)), ((2.5, 0.0, -1.0), (0.0, -1.2, 0.7))):
        a, b = c.getQuaternionFromEuler(e1), c.getQuaternionFromEuler(e2)
        ours = frames.mul(a, b)
        theirs = c.multiplyTransforms([0, 0, 0], a, [0, 0, 0], b)[1]
        sign = 1.0 if sum(x * y for x, y in zip(ours, theirs, strict=True)) >= 0 else -1.0
        assert [sign * v for v in ours] == pytest.approx(list(theirs), abs=1e-6)
        v = (0.3, -0.2, 0.5)
        assert frames.rotate(a, v) == pytest.approx(c.multiplyTransforms([0, 0, 0], a, v, [0, 0, 0, 1])[0], abs=1e-6)
    down = frames.down(0.3)
    m = c.getMatrixFromQuaternion(down)
    assert (m[1], m[4], m[8]) == pytest.approx((-math.sin(0.3), math.cos(0.3), -1.0))  # jaw axis, z down
