"""One yardstick: every cell is evaluated with the same reward whatever kg_prior is; the graph
shapes the training reward only."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from kgad.algos import evaluate
from kgad.envs.scripted import ScriptedGrasp
from kgad.pipeline.config import compose_config
from kgad.pipeline.envs import EVAL, TRAIN, grasp_env_factory, grasp_strategy_of, reward_setup
from kgad.pipeline.resolve import resolve_cell

PINNED = ["design.length=0.06", "design.force=80", "design.friction=0.7", "design.stroke=0.1"]
GEAR = ["design.length=0.04", "design.force=10", "design.friction=0.6", "design.stroke=0.06"]


def cfg_for(*overrides: str):
    return compose_config(*overrides)


class ScriptedPolicy:
    """The scripted grasp as a TensorDict policy, for the evaluation path that scores learners."""

    def __init__(self, make_env, cfg) -> None:
        env = make_env()
        self.scripted = ScriptedGrasp.for_env(env, grasp_strategy_of(cfg))
        env.close()

    def reset(self) -> None:
        self.scripted.reset()

    def __call__(self, td: TensorDict) -> TensorDict:
        td["action"] = torch.as_tensor(self.scripted(td["observation"].numpy()))
        return td


def test_the_same_design_and_policy_score_the_same_under_kg_prior_on_and_off():
    results, setups = {}, {}
    for prior in ("on", "off"):
        cfg = cfg_for("task=gear", f"kg_prior={prior}", "sim.arm=floating", *GEAR)
        res = resolve_cell(cfg, strict=False)
        make_eval = grasp_env_factory(cfg, res, EVAL)
        result = evaluate(make_eval, ScriptedPolicy(make_eval, cfg), episodes=1, grasps=3, seed=0)
        results[prior] = {k: v for k, v in result.metrics().items()}
        setups[prior] = (reward_setup(cfg, res, TRAIN), reward_setup(cfg, res, EVAL))
    assert results["on"] == results["off"]
    assert results["on"]["eval/success_rate"] == 1.0  # the yardstick scores a real grasp
    (train_on, eval_on), (train_off, eval_off) = setups["on"], setups["off"]
    assert eval_on == eval_off and eval_on.source == "config"
    # the graph shapes the training reward only: the gear's alignment bonus, the graph's ranges
    assert train_on.source == "graph" and train_off.source == "config"
    assert train_on.reward.alignment_bonus != eval_on.reward.alignment_bonus
    assert train_on.cost_ranges != eval_on.cost_ranges


def test_the_evaluation_reward_splits_into_task_design_and_action():
    cfg = cfg_for("task=cube", "sim.arm=floating", *PINNED)
    res = resolve_cell(cfg, strict=False)
    make_eval = grasp_env_factory(cfg, res, EVAL)
    r = evaluate(make_eval, ScriptedPolicy(make_eval, cfg), episodes=2, grasps=1, seed=1)
    assert r.avg_reward == pytest.approx(r.task_reward + r.design_cost + r.action_cost)
    assert r.task_reward > 14  # every bonus of a clean grasp-carry-place
    assert r.damage_rate == 0 and r.slip_rate == 0 and r.lift_rate == 1
    assert r.peak_force == pytest.approx(80, rel=0.15)  # the clamping force the design states


def test_a_graph_profile_may_not_change_the_tasks_events():
    """The training reward may take the graph's weights and design-check facts, never an event
    threshold: that would change the task the policy is trained on, not its reward."""
    from kgad.envs import RewardConfig
    from kgad.envs.task import TaskThresholds
    from kgad.kg import GraphError
    from kgad.pipeline.envs import graph_reward

    reward, th = graph_reward(RewardConfig(), TaskThresholds(), {"alignment_bonus": 2.0, "safety_distance": 0.01})
    assert reward.alignment_bonus == 2.0 and th.safety_distance == 0.01
    with pytest.raises(GraphError, match="place_tolerance"):
        graph_reward(RewardConfig(), TaskThresholds(), {"place_tolerance": 0.05})


@pytest.mark.parametrize(("prior", "reward", "train_source"), [("on", "false", "config"), ("off", "true", "graph")])
def test_mechanism_reward_alone_switches_the_training_reward_never_the_evaluation(prior, reward, train_source):
    cfg = cfg_for("task=gear", f"kg_prior={prior}", f"kg_prior.reward={reward}", *GEAR)
    res = resolve_cell(cfg)
    train, score = reward_setup(cfg, res, TRAIN), reward_setup(cfg, res, EVAL)
    assert train.source == train_source and score.source == "config"
    graph_shaped = train.source == "graph"
    from kgad import kg

    profile = kg.reward_weights(kg.load_graph(), "Gear")["alignment_bonus"]  # the graph's gear profile
    configured = cfg.reward.alignment_bonus
    assert profile != configured
    assert train.reward.alignment_bonus == (profile if graph_shaped else configured)
    assert score.reward.alignment_bonus == configured
    assert (train.reward == score.reward) == (not graph_shaped)
