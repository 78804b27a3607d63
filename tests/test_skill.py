"""The grasp-level env: one step is one whole attempt; the prior at zero is the scripted probe; the
attempt's reward is its control-level rewards summed; the free choices change what the physics does."""

from __future__ import annotations

import math

import numpy as np
import pytest

from kgad.envs.scripted import ScriptedGrasp
from kgad.envs.skill import CHOICES, GraspSkill, SkillRanges, symmetry_yaw_range
from kgad.pipeline.config import ConfigError, compose_config
from kgad.pipeline.envs import action_dim, grasp_env_factory, grasp_strategy_of, make_env_factory
from kgad.pipeline.resolve import resolve_cell


def skill_for(task: str, prior: bool, *overrides: str) -> GraspSkill:
    cfg = compose_config(f"task={task}", "env=skill", "sim.arm=floating", *overrides)  # overrides win
    return GraspSkill(grasp_env_factory(cfg, resolve_cell(cfg)), grasp_strategy_of(cfg), SkillRanges(), prior)


def control_attempt(env, policy, seed: int) -> tuple[float, dict, int]:
    """One attempt of ``policy`` on the control-level env: (summed reward, last info, steps)."""
    obs, _ = env.reset(seed=seed)
    policy.reset()
    total, steps, done, info = 0.0, 0, False, {}
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        steps += 1
        done = terminated or truncated
    return total, info, steps


@pytest.mark.parametrize("task", ["cube", "gear"])
def test_the_prior_with_zero_correction_is_the_scripted_probe_exactly(task):
    skill = skill_for(task, prior=True)
    try:
        skill.reset(seed=5)
        _, reward, terminated, truncated, info = skill.step(np.zeros(len(CHOICES)))
        probe = ScriptedGrasp.for_env(skill.env, skill.strategy)
        expected, probe_info, steps = control_attempt(skill.env, probe, seed=5)
    finally:
        skill.close()
    assert (terminated, truncated) == (True, False)  # one attempt per episode
    assert reward == expected and info["steps"] == steps
    assert info["success"] == probe_info["success"] and info["peak_force"] == probe_info["peak_force"]


def test_an_attempts_reward_is_the_sum_of_its_control_level_rewards_and_terms():
    skill = skill_for("cube", prior=False)
    action = np.array([0.1, -0.6, 0.3, -0.2], dtype=np.float32)
    try:
        obs, _ = skill.reset(seed=11)
        controller, _ = skill.plan(action, obs)
        _, reward, _, _, info = skill.step(action)
        expected, _, steps = control_attempt(skill.env, controller, seed=11)
    finally:
        skill.close()
    assert reward == pytest.approx(expected, abs=1e-9) and info["steps"] == steps
    assert sum(info["reward_terms"].values()) == pytest.approx(reward, abs=1e-6)


def test_an_attempt_ends_once_its_jaws_close_on_nothing_with_the_outcome_of_running_on():
    """Fingertips 6 cm above the table close over the gear (2 cm tall): no hold ever comes. The
    attempt ends after close_steps (the screw drive's full stroke twice over, plus the squeeze)
    and fails, as the same attempt run on to the step limit does, 390 idle steps later."""
    skill = skill_for("gear", prior=False)
    action = np.array([0.0, 1.0, 0.0, 0.0])  # the tip height at the top of its range
    try:
        e = skill.inner
        travel_steps = (0.5 * e.design.stroke / e.facts.closing_speed) / 0.05  # 20 Hz control
        assert skill.close_steps == math.ceil(2 * travel_steps) + skill.strategy.squeeze_steps
        skill.reset(seed=3)
        _, reward, _, _, info = skill.step(action)
        obs, _ = skill.reset(seed=3)
        controller, _ = skill.plan(action, obs)
        _, ran_on, steps = control_attempt(skill.env, controller, seed=3)
    finally:
        skill.close()
    assert info["attempt_end"] == "closed_without_hold" and not info["success"] and not ran_on["success"]
    assert info["steps"] < skill.close_steps + 40 and steps == skill.inner.max_episode_steps
    assert ran_on["lifted"] == info["lifted"] is False


def test_jaws_turned_off_the_cubes_faces_fail_where_the_prior_succeeds():
    """The jaw yaw is a choice that matters: 45 degrees off the cube's faces the pads meet its edges."""
    skill = skill_for("cube", True, "sim.arm=kuka")
    off_45 = np.zeros(len(CHOICES), dtype=np.float32)
    off_45[0] = 0.5  # a shift of half the action times the range (pi wide): pi/4
    try:
        results = {}
        for name, action in (("prior", np.zeros(len(CHOICES), dtype=np.float32)), ("off", off_45)):
            skill.reset(seed=2)
            _, _, _, _, info = skill.step(action)
            results[name] = info
    finally:
        skill.close()
    turned = abs(results["off"]["choice_jaw_yaw"] - results["prior"]["choice_jaw_yaw"])
    assert turned == pytest.approx(math.pi / 4, abs=1e-6)
    assert results["prior"]["success"] and not results["off"]["success"]


def test_without_the_prior_the_action_maps_over_the_generic_ranges():
    ranges = SkillRanges()
    for name in CHOICES:
        low, high = getattr(ranges, name)
        assert ranges.value(name, -1.0) == pytest.approx(low) and ranges.value(name, 1.0) == pytest.approx(high)
        assert ranges.value(name, 0.0) == pytest.approx(0.5 * (low + high))
        assert ranges.action(name, ranges.value(name, 0.3)) == pytest.approx(0.3)
        assert ranges.value(name, 7.0) == pytest.approx(high)  # clipped
    skill = skill_for("cube", prior=False)
    try:
        obs, _ = skill.reset(seed=0)
        _, choices = skill.plan(np.array([1.0, -1.0, 0.0, 1.0]), obs)
    finally:
        skill.close()
    assert choices == pytest.approx({"jaw_yaw": math.pi / 2, "tip_height": 0.0, "lift_speed": 0.55,
                                     "touchdown_speed": 1.0})


def test_the_objects_yaw_is_drawn_over_its_symmetry_period():
    skill = skill_for("cube", prior=False)
    try:
        period = skill.inner.alignment[0]
        yaws = []
        for seed in range(40):
            obs, _ = skill.reset(seed=seed)
            yaws.append(float(obs[12]))  # the wrist is at yaw 0: the object's world yaw
    finally:
        skill.close()
    assert period == pytest.approx(math.pi / 2) and symmetry_yaw_range(period) == pytest.approx(math.pi / 4)
    assert max(abs(y) for y in yaws) <= math.pi / 4 + 1e-6 and max(abs(y) for y in yaws) > 0.6
    assert symmetry_yaw_range(0.0) == pytest.approx(math.pi)  # a round object: any yaw


def test_env_skill_is_a_cell_option_with_its_own_action_and_checked_ranges():
    cfg = compose_config("task=cube", "env=skill", "sim.arm=floating")
    env = make_env_factory(cfg, resolve_cell(cfg))()
    try:
        assert isinstance(env, GraspSkill) and env.prior  # kg_prior=on: the action prior
        assert env.action_space.shape == (action_dim(cfg),) == (len(CHOICES),)
    finally:
        env.close()
    assert action_dim(compose_config()) == len(CHOICES)  # the default: one step, one grasp
    assert action_dim(compose_config("env=control")) == 5  # the control-level command
    with pytest.raises(ConfigError, match=r"env.ranges.tip_height=\[0.1, 0.0\] is not allowed"):
        compose_config("env=skill", "env.ranges.tip_height=[0.1,0.0]")
    with pytest.raises(ConfigError, match=r"env.attempt_steps=0 is not allowed"):
        compose_config("env=skill", "env.attempt_steps=0")


def test_the_choices_sweep_reports_every_choice_at_every_point_into_the_readme(tmp_path):
    from kgad.tools.choices import BEGIN, END, main

    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{BEGIN}\nold\n{END}\nrest\n")
    assert main(["--tasks", "cube", "--designs", "graph", "--seeds", "1", "--points", "2", "--readme", str(readme),
                 "sim.arm=floating"]) == 0
    text = readme.read_text()
    rows = [line for line in text.splitlines() if line.startswith("| cube | graph |")]
    assert [row.split(" | ")[2] for row in rows] == list(CHOICES) and "old" not in text
    assert all(row.count("/1 (") == 2 for row in rows)  # two points of one attempt each
    assert "| jaw_yaw | -45°" in text and text.startswith("intro\n") and text.endswith("rest\n")


@pytest.mark.slow
def test_a_short_ppo_training_on_the_skill_env_beats_the_untrained_policy_on_the_cube():
    """Without the prior the untrained policy picks the ranges' centres: the jaws stay at world
    yaw 0 whatever the cube's yaw (drawn over ±45°), and most of its attempts fail (measured: 4 of
    20). After 256 attempts of PPO the policy succeeds (measured: 20 of 20), scored on the same 20
    attempts by the one yardstick."""
    from kgad.algos import evaluate, train
    from kgad.algos.evaluation import ZeroAction
    from kgad.pipeline.envs import EVAL, TRAIN

    cfg = compose_config("task=cube", "kg_prior=off", "sim.arm=floating")
    res = resolve_cell(cfg)
    trained = train(make_env_factory(cfg, res, TRAIN), cfg.algo, total_frames=256, frames_per_batch=64, seed=0,
                    workers=1, progress=False)
    make_eval = make_env_factory(cfg, res, EVAL)
    learned = evaluate(make_eval, trained.actor, episodes=1, grasps=20, seed=0, workers=1)
    untrained = evaluate(make_eval, ZeroAction(len(CHOICES)), episodes=1, grasps=20, seed=0, workers=1)
    assert untrained.success_rate <= 0.4 and learned.success_rate >= untrained.success_rate + 0.4, (untrained, learned)
