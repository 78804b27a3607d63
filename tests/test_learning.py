"""PPO learns on the grasp task itself: a short training beats the untrained policy on what the
grasps achieve (the task terms of the evaluation reward), with no knowledge to lean on."""

from __future__ import annotations

import pytest
import torch
from torchrl.data import Bounded

from kgad.algos import train
from kgad.algos.evaluation import evaluate
from kgad.algos.ppo import build_actor
from kgad.envs.grasp import ACTION_DIM
from kgad.pipeline.envs import EVAL, TRAIN, make_env_factory
from kgad.pipeline.resolve import resolve_cell


@pytest.mark.slow
def test_a_short_ppo_training_beats_the_untrained_policy_on_the_task_terms(typed_cfg):
    """kg_prior=off (no base controller, no graph reward): the untrained policy's mode is an action
    near zero, so its gripper stays where it starts and the approach terms charge the whole
    distance to the egg on every step. On env=control, 8 batches of PPO are enough to move towards it; the two
    policies are scored on the same 10 seeded attempts by the one evaluation yardstick, and only its
    task terms (approach, alignment, contact, lift, move, place, damage, drop) count here."""
    cfg = typed_cfg("task=egg", "kg_prior=off", "env=control", "budget=quick", "seed=1")
    res = resolve_cell(cfg)
    make_env, make_eval_env = make_env_factory(cfg, res, TRAIN), make_env_factory(cfg, res, EVAL)
    trained = train(make_env, cfg.algo, total_frames=8192, frames_per_batch=1024, seed=cfg.seed, progress=False)
    obs_dim = make_eval_env().observation_space.shape[0]
    torch.manual_seed(cfg.seed)
    untrained = build_actor(obs_dim, ACTION_DIM, list(cfg.algo.hidden_sizes),
                            Bounded(low=-1.0, high=1.0, shape=(ACTION_DIM,)), init_std=cfg.algo.init_std)
    protocol = dict(episodes=1, grasps=10, seed=0)
    before, after = evaluate(make_eval_env, untrained, **protocol), evaluate(make_eval_env, trained.actor, **protocol)
    assert before.task_reward < 0  # it never grasps: only the approach terms' charges
    # a quarter of the untrained policy's charges saved (measured: about a third to a half)
    assert after.task_reward > before.task_reward + 0.25 * abs(before.task_reward), (before, after)
