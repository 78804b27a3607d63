"""The physics decides what it really decides: finger reach, stroke, force, friction and finger
bending are measured in the simulation, each against the graph's rule for it; resets are clean."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from kgad import kg
from kgad.envs import GraspEnv
from kgad.mechanics import G, closing_time, tip_deflection
from kgad.tools.probe import probe

GRAPH = kg.load_graph()
SPECS = {task: kg.object_spec(GRAPH, task) for task in ("egg", "cube", "gear")}
RECOMMENDED = {task: kg.recommend(GRAPH, task) for task in SPECS}
#: the widest design of the generic ranges (conf/config.yaml generic)
LONGEST, WIDEST = 0.20, 0.15


def grasp(task: str, *overrides: str, seeds: int = 2) -> list[dict]:
    """Scripted grasps on the floating arm (the same gripper and contacts as the KUKA)."""
    return [probe([f"task={task}", "sim.arm=floating", f"seed={s}", *overrides]) for s in range(seeds)]


@pytest.mark.parametrize("task", sorted(SPECS))
def test_resets_are_clean_at_the_longest_finger_and_widest_stroke(task):
    """100 seeds: the pre-grasp pose keeps the fingertips above the object, no contact at step 0."""
    design = RECOMMENDED[task].replace(length=LONGEST, stroke=WIDEST)
    env = GraspEnv(task=task, design=design, object_spec=SPECS[task], facts=kg.gripper_facts(GRAPH, task))
    try:
        for seed in range(100):
            obs, info = env.reset(seed=seed)
            assert not env.robot.touches(env.object.uid), seed
            assert info["contact_at_reset"] is False and obs[13] == 0 and obs[14] == 0
        _, _, _, _, info = env.step(env.action_space.sample() * 0)
        assert info["peak_force"] == 0.0  # no contact-force spike at the first step
    finally:
        env.close()


def test_a_long_finger_bends_as_the_cantilever_rule_says():
    """At L = 0.2 m on the cube at its recommended force, the measured tip deflection agrees with
    (F/2) L^3 / (3 E I) within 25%."""
    (report,) = grasp("cube", f"design.length={LONGEST}", seeds=1)
    d = RECOMMENDED["cube"]
    facts = kg.gripper_facts(GRAPH, "cube")
    rule = tip_deflection(0.5 * d.force, LONGEST, facts.finger_modulus, d.finger_width, d.finger_thickness)
    assert report["grasped"] or report["steps_to_grasp"]
    assert report["tip_deflection"] == pytest.approx(rule, rel=0.25)
    (short,) = grasp("cube", "design.length=0.05", seeds=1)
    assert short["tip_deflection"] < 0.05 * report["tip_deflection"]  # (0.05 / 0.2)^3 = 1.6%


def test_the_egg_breaks_by_the_clamping_force_alone():
    """Shipped graph: a force above the egg's 25 N damage force breaks it while its Hertz pressure
    stays below the damage pressure; 24 N carries it intact."""
    limits = kg.thresholds(GRAPH, "egg")
    broken, intact = grasp("egg", "design.force=27", seeds=1)[0], grasp("egg", "design.force=24", seeds=1)[0]
    assert broken["damaged"] and not broken["success"]
    assert broken["peak_force"] > limits["damage_force"]
    assert broken["peak_pressure"] < limits["damage_pressure"]
    assert intact["success"] and not intact["damaged"] and intact["peak_force"] < limits["damage_force"]


def test_a_finger_too_short_to_reach_the_eggs_equator_loses_it():
    """The pads must reach the egg's equator. With the palm 5 mm above the egg and the pad ending
    2 mm above the fingertip, a shorter finger presses the pad's lower edge on the upper shell,
    where the contact normal points down and out, and the squeeze pushes the egg out of the grasp.
    The probe sweep puts the least length at 2.7-2.9 cm (pads reaching 2.0-2.2 cm down, the
    equator at 2.1 cm); the graph's FingerReach bound adds its 10 mm palm distance: 3.1 cm."""
    r = 0.5 * SPECS["egg"].height
    assert all(not x["success"] for x in grasp("egg", "design.length=0.015"))
    assert all(x["success"] for x in grasp("egg", "design.length=0.035"))
    reach = kg.feasible_bounds(GRAPH, "egg", "length", RECOMMENDED["egg"].as_dict()).lower
    assert reach == pytest.approx(0.01 + r)


@pytest.mark.parametrize("task", sorted(SPECS))
def test_a_stroke_narrower_than_the_object_cannot_grasp_it(task):
    width = SPECS[task].grasp_width
    assert all(not r["success"] and not r["lifted"] for r in grasp(task, f"design.stroke={0.8 * width:.4f}"))
    assert all(r["success"] for r in grasp(task, f"design.stroke={width + 0.012:.4f}"))


@pytest.mark.parametrize("task", ["cube", "gear"])
def test_force_below_the_weight_over_friction_slips(task):
    """The least lifting force lies within 10% above m g / mu (the lift's acceleration adds a few
    percent); the graph's force law asks for m (g + a) s / mu, a margin the physics does not need."""
    spec, mu = SPECS[task], RECOMMENDED[task].friction
    least = spec.mass * G / mu
    assert all(not r["lifted"] for r in grasp(task, f"design.force={0.95 * least:.4f}"))
    assert all(r["success"] for r in grasp(task, f"design.force={1.10 * least:.4f}"))
    assert kg.feasible_bounds(GRAPH, task, "force", RECOMMENDED[task].as_dict()).lower > 2 * least


def test_a_larger_stroke_costs_closing_time():
    narrow, wide = (grasp("cube", f"design.stroke={s}", seeds=1)[0] for s in (0.09, 0.15))
    facts = kg.gripper_facts(GRAPH, "cube")
    width = SPECS["cube"].grasp_width
    extra = closing_time(0.15, width, facts.closing_speed) - closing_time(0.09, width, facts.closing_speed)
    extra_steps = extra * 20  # 20 control steps per second
    assert wide["steps_to_grasp"] - narrow["steps_to_grasp"] == pytest.approx(extra_steps, abs=2)


def test_probe_refuses_a_non_finite_design_value_naming_the_key():
    out = subprocess.run([sys.executable, "-m", "kgad.tools.probe", "task=cube", "design.length=nan"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2
    assert "design.length" in out.stderr and "finite" in out.stderr
    assert "argv[0]" not in out.stdout + out.stderr and "build time" not in out.stdout + out.stderr


def test_probe_json_has_the_design_measures_and_only_finite_numbers():
    out = subprocess.run([sys.executable, "-m", "kgad.tools.probe", "task=gear", "sim.arm=floating"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("task_reward", "design_cost", "tip_deflection", "contact_at_reset", "steps_to_grasp"):
        assert key in report
    assert report["contact_at_reset"] is False and report["steps_to_grasp"] > 0
    assert report["reward"] == pytest.approx(
        report["task_reward"] + report["design_cost"] + report["reward_terms"]["action"]
    )
    assert all(math.isfinite(v) for v in report["reward_terms"].values())


def test_a_rigid_box_needs_no_finger_depth_so_its_length_optimum_is_the_design_cost():
    """The physics puts no length boundary for the cube inside the generic range: friction on a
    flat face holds it with a finger of the range's lower end (3 cm: about 2 cm of pad, against the
    graph's FingerReach bound of 5 cm); what a longer finger changes is its cost (material, bending)."""
    shortest, short, long_ = (grasp("cube", f"design.length={L}") for L in (0.03, 0.05, 0.09))
    assert all(r["success"] for r in shortest + short + long_)
    assert shortest[0]["task_reward"] == pytest.approx(long_[0]["task_reward"], abs=0.5)
    assert short[0]["design_cost"] > long_[0]["design_cost"]
    # the reward's geometric-feasibility rule (pads over half the height) still charges 3 cm
    assert shortest[0]["reward_terms"]["feasibility"] < 0 < short[0]["reward_terms"]["feasibility"]
