"""Grasp physics: the friction law mu*F against the load, the coupled fingers, egg damage, the gear's
teeth, the success criteria and the scripted task, in both arm modes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kgad import kg
from kgad.design import Design
from kgad.envs import GraspEnv, RewardConfig
from kgad.envs.scripted import ScriptedGrasp
from kgad.envs.success import SuccessConfig
from kgad.facts import ContactModel, ObjectSpec
from kgad.mechanics import G, hertz_peak_pressure

ARMS = ("kuka", "floating")
CUBE = ObjectSpec("Cube", "box", (0.08, 0.08, 0.08), 1.5)
GEAR = ObjectSpec("Gear", "gear", (0.04, 0.04, 0.02), 0.2, teeth=34, tooth_height=0.0025)
#: Hertz model of the egg: equivalent radius of the ellipsoid at the jaw contact, a soft pad.
EGG_CONTACT = ContactModel(radius=0.0275, e_star=1.0e8, damage_pressure=2.1e6)
EGG = ObjectSpec("Egg", "ellipsoid", (0.055, 0.042, 0.042), 0.054, damage_force=25.0, contact=EGG_CONTACT)
SPECS = {"cube": CUBE, "gear": GEAR, "egg": EGG}
DESIGNS = {
    "cube": Design(length=0.06, force=80.0, friction=0.5, stroke=0.10),
    "gear": Design(length=0.04, force=10.0, friction=0.6, stroke=0.06),
    "egg": Design(length=0.05, force=5.0, friction=0.8, stroke=0.06),
}
MU = 0.5
#: the shipped graph's gripper facts (finger compliance, closing speed) with the cube's pad
FACTS = kg.gripper_facts(kg.load_graph(), "cube")
#: the shipped graph's grasp strategy (the gripper's, the same for every task object)
STRATEGY = kg.grasp_strategy(kg.load_graph(), "Cube")


def cube_design(ratio: float) -> Design:
    """A design whose force is ``ratio`` times the least force m g / mu that holds the cube."""
    return Design(length=0.06, force=ratio * CUBE.mass * G / MU, friction=MU, stroke=0.10)


def episode(task: str, design: Design, arm: str = "kuka", seed: int = 3, steps: int = 120, place: bool = True, **kw):
    """One scripted episode: (heights, infos, motor forces while squeezing, finger joint values)."""
    spec = kw.pop("spec", SPECS[task])
    env = GraspEnv(task=task, design=design, object_spec=spec, facts=FACTS, arm=arm, max_episode_steps=steps, **kw)
    try:
        obs, _ = env.reset(seed=seed)
        policy = ScriptedGrasp.for_env(env, STRATEGY, place=place)
        heights, infos, motor, travel = [], [], [], []
        for _ in range(steps):
            obs, _, term, trunc, info = env.step(policy(obs))
            heights.append(info["object_height"])
            infos.append(info)
            if policy.phase_name in ("close", "lift") and obs[13] and obs[14]:
                state = env.unwrapped.robot.finger_state()
                motor.append(state[2:])
                travel.append(state[:2])
            if term or trunc:
                break
        return np.array(heights), infos, motor, travel
    finally:
        env.close()


# -- friction law ---------------------------------------------------------------------------------


def lifts(task: str, friction: float, force: float, arm: str) -> bool:
    """A lift-only scripted episode (object centred, yaw 0): still held half way up at the end."""
    design = DESIGNS[task].replace(friction=friction, force=force)
    env = GraspEnv(
        task=task, design=design, object_spec=SPECS[task], facts=FACTS, arm=arm, yaw_range=0.0, area=(0, 0, 0, 0)
    )
    try:
        obs, _ = env.reset(seed=0)
        policy = ScriptedGrasp.for_env(env, STRATEGY, place=False)
        info: dict = {}
        for _ in range(60):
            obs, _, term, trunc, info = env.step(policy(obs))
            if (policy.phase_name == "lift" and policy._ramp > 30) or term or trunc:
                break
        return bool(info["object_height"] >= 0.5 * env.lift_height and obs[13] and obs[14])
    finally:
        env.close()


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("task", ["cube", "gear"])
def test_friction_law_least_lifting_force(task, arm):
    """Bisection on F (6 steps in [0.5, 2] m g / mu) finds the least lifting force within 10% of m g / mu."""
    found = {}
    for mu in (0.3, 0.6, 1.0):
        ref = SPECS[task].mass * G / mu
        lo, hi = 0.5, 2.0
        assert lifts(task, mu, hi * ref, arm) and not lifts(task, mu, lo * ref, arm)
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if lifts(task, mu, mid * ref, arm):
                hi = mid
            else:
                lo = mid
        found[mu] = hi
    for mu, ratio in found.items():
        assert ratio == pytest.approx(1.0, abs=0.1), (mu, found)


def test_enough_force_lifts_the_cube():
    heights, infos, _, _ = episode("cube", cube_design(2.5), steps=45, place=False)
    assert heights.max() >= 0.08
    assert heights[-1] >= 0.08  # still held at the end
    assert any(i["lifted"] for i in infos)


def test_too_little_force_slips():
    heights, infos, motor, _ = episode("cube", cube_design(0.4), steps=45, place=False)
    assert motor, "the fingers never closed on the cube"
    assert heights.max() < 0.02
    assert not any(i["lifted"] for i in infos)


# -- the coupled fingers ------------------------------------------------------------------------------


@pytest.mark.parametrize("arm", ARMS)
def test_coupled_fingers_clamp_with_the_design_force(arm):
    design = cube_design(2.5)
    env = GraspEnv(task="cube", design=design, object_spec=CUBE, facts=FACTS, arm=arm)
    try:
        u = env.unwrapped
        c = u.sim.client
        for link in u.robot.fingers:  # each finger's motor is limited to F/2
            assert c.getJointInfo(u.robot.uid, link)[10] == pytest.approx(design.force / 2)
        obs, _ = env.reset(seed=0)
        # the object 6 mm off the clamping centre: the screw still closes both fingers alike
        x, y = float(obs[0]), float(obs[1]) + 0.006
        u.object.spawn(x, y, 0.0)
        for _ in range(6):
            obs, *_ = env.step(np.array([0, 0, -1, 0, -1], dtype=np.float32))
        forces, motors, gaps = [], [], []
        for _ in range(10):
            obs, _, _, _, info = env.step(np.array([0, 0, 0, 0, 1], dtype=np.float32))
            if obs[13] and obs[14]:
                ql, qr, ml, mr = u.robot.finger_state()
                forces.append(info["grip_force"])
                motors.append((abs(ml), abs(mr)))
                gaps.append(abs(ql - qr))
        assert len(forces) >= 5
        assert np.median(forces[2:]) == pytest.approx(design.force, rel=0.08)  # sum of both jaws = F
        for ml, mr in motors[2:]:
            assert ml == pytest.approx(design.force / 2, rel=0.02)
            assert mr == pytest.approx(design.force / 2, rel=0.02)
        assert max(gaps) < 1.5e-3  # equal travel: the clamping centre stays put
        assert abs(float(obs[8]) - float(obs[1])) < 2e-3  # the object was centred between the jaws
    finally:
        env.close()


def test_finger_mass_from_density():
    design = DESIGNS["cube"].replace(finger_density=7800.0)
    env = GraspEnv(task="cube", design=design, object_spec=CUBE, facts=FACTS, arm="floating")
    try:
        u = env.unwrapped
        mass = u.sim.client.getDynamicsInfo(u.robot.uid, u.robot.left)[0]
        assert mass == pytest.approx(7800.0 * design.length * design.finger_width * design.finger_thickness)
    finally:
        env.close()


def test_pad_friction_is_the_design_friction():
    env = GraspEnv(task="cube", design=cube_design(2.5), object_spec=CUBE, facts=FACTS)
    try:
        env.reset(seed=0)
        u = env.unwrapped
        c = u.sim.client
        for link in u.robot.fingers:
            assert c.getDynamicsInfo(u.robot.uid, link)[1] == pytest.approx(MU)
        # PyBullet multiplies the pair's coefficients: the object's 1.0 leaves mu unchanged
        assert c.getDynamicsInfo(u.object.uid, -1)[1] == pytest.approx(1.0)
    finally:
        env.close()


# -- the egg ------------------------------------------------------------------------------------------


def test_egg_squeezed_too_hard_breaks():
    _, infos, _, _ = episode("egg", DESIGNS["egg"].replace(force=40.0), arm="floating")
    last = infos[-1]
    assert last["damage"] and not last["success"]
    assert last["peak_force"] > EGG.damage_force
    assert last["reward_terms"]["damage"] < 0
    assert len(infos) < 40  # the damage ended the episode at the grasp


def test_egg_breaks_by_contact_pressure_below_the_force_limit():
    design = DESIGNS["egg"].replace(force=10.0)  # 10 N < 25 N, but 5 N per jaw exceeds the pressure
    assert hertz_peak_pressure(5.0, EGG_CONTACT.radius, EGG_CONTACT.e_star) > EGG_CONTACT.damage_pressure
    _, infos, _, _ = episode("egg", design, arm="floating")
    last = infos[-1]
    assert last["damage"] and not last["success"]
    assert last["peak_force"] < EGG.damage_force
    assert last["peak_pressure"] > EGG_CONTACT.damage_pressure


@pytest.mark.parametrize("arm", ARMS)
def test_egg_gently_is_carried_intact(arm):
    assert hertz_peak_pressure(2.5, EGG_CONTACT.radius, EGG_CONTACT.e_star) < EGG_CONTACT.damage_pressure
    _, infos, _, _ = episode("egg", DESIGNS["egg"], arm=arm)
    last = infos[-1]
    assert last["lifted"] and last["placed"] and last["success"]
    assert not last["damage"]
    assert last["peak_force"] < 0.5 * EGG.damage_force


# -- the gear -----------------------------------------------------------------------------------------


def test_gear_grasp_depends_on_its_orientation():
    """Pads on a tooth tip touch one tooth face; pads over a gap touch the two teeth beside it."""
    env = GraspEnv(
        task="gear", design=DESIGNS["gear"], object_spec=GEAR, facts=FACTS, arm="floating", yaw_range=0.0, area=(0, 0, 0, 0)
    )
    try:
        u = env.unwrapped
        env.reset(seed=0)
        assert u.object.collision_shapes() == GEAR.teeth + 1
        spread = {}
        for name, yaw in (("gap", 0.0), ("tooth", math.pi / GEAR.teeth)):
            obs, _ = env.reset(seed=0)
            u.object.spawn(float(obs[0]), float(obs[1]), yaw)
            for _ in range(6):
                env.step(np.array([0, 0, -1, 0, -1], dtype=np.float32))
            for _ in range(8):
                env.step(np.array([0, 0, 0, 0, 1], dtype=np.float32))
            pts = u.sim.client.getContactPoints(bodyA=u.robot.uid, bodyB=u.object.uid, linkIndexA=u.robot.pads[0])
            xs = [p[6][0] for p in pts]
            assert xs
            spread[name] = max(xs) - min(xs)
        tip, root = GEAR.size[1] / 2, GEAR.size[1] / 2 - GEAR.tooth_height
        pitch = 2 * math.pi * root / GEAR.teeth
        assert spread["tooth"] < 0.6 * pitch < spread["gap"]
        assert spread["gap"] == pytest.approx(2 * math.pi * tip / GEAR.teeth, rel=0.5)
    finally:
        env.close()


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("task", ["cube", "gear"])
def test_scripted_full_task_succeeds(task, arm):
    heights, infos, _, _ = episode(task, DESIGNS[task], arm=arm)
    last = infos[-1]
    assert last["lifted"] and last["moved"] and last["placed"] and last["success"], last
    assert last["reward_terms"]["place"] > 0
    assert abs(last["object_height"]) < 0.01
    assert any(i["aligned"] for i in infos)
    assert sum(i["reward_terms"]["alignment"] for i in infos) > 0
    cfg = SuccessConfig()
    assert last["slip"] <= cfg.max_slip and last["rotation"] <= cfg.max_rotation
    assert 0 < last["impact"] <= cfg.max_impact and last["tilt"] <= cfg.max_tilt


def test_success_criteria_can_fail():
    strict = SuccessConfig(max_impact=1e-4, max_slip=1e-5)
    _, infos, _, _ = episode("cube", DESIGNS["cube"], arm="floating", success=strict)
    last = infos[-1]
    assert last["placed"] and not last["success"]
    assert last["impact_ok"] is False and last["slip_ok"] is False and last["tilt_ok"] is True
    assert last["reward_terms"]["place"] == 0


def test_holding_at_the_target_earns_nothing_placing_does():
    """Potential-based shaping: once carried to the target, holding the object for the rest of the
    episode pays no more than its action cost, so placing it (the place bonus) is what pays."""
    env = GraspEnv(task="cube", design=DESIGNS["cube"], object_spec=SPECS["cube"], facts=FACTS, arm="floating",
                   max_episode_steps=200)
    try:
        obs, _ = env.reset(seed=3)
        policy = ScriptedGrasp.for_env(env, STRATEGY)
        carried, info = 0.0, {}
        for _ in range(200):
            obs, r, term, trunc, info = env.step(policy(obs))
            carried += r
            if info["moved"]:
                break
        assert info["moved"] and not (term or trunc)
        hold = np.array([0, 0, 0, 0, 1], dtype=np.float32)
        held = [env.step(hold) for _ in range(60)]
        assert all(i["lifted"] and i["grip_force"] > 0 for *_, i in held)  # still held
        held_reward = sum(r for _, r, *_ in held)
        action_cost = sum(i["reward_terms"]["action"] for *_, i in held)
        assert held_reward == pytest.approx(action_cost, abs=0.05)  # shaping ~0: small jitter only
        assert held_reward < 0 < RewardConfig().place_bonus
    finally:
        env.close()
