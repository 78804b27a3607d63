"""The evaluation path: the fast mode policy equals the actor's deterministic action, and worker
processes give the same figures as one process (every attempt has its own seed)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.data import Bounded
from torchrl.envs.utils import ExplorationType, set_exploration_type

from kgad import kg
from kgad.algos.evaluation import TanhMode, as_numpy_policy, evaluate, numpy_policy
from kgad.algos.ppo import build_actor
from kgad.envs import GraspEnv

GRAPH = kg.load_graph()


def actor(seed: int = 0):
    torch.manual_seed(seed)
    a = build_actor(15, 5, [16, 16], Bounded(-1, 1, shape=(5,)))
    with torch.no_grad():
        a(TensorDict({"observation": torch.zeros(15)}, batch_size=[]))
    return a


def make_env():
    return GraspEnv(
        task="gear", design=kg.recommend(GRAPH, "gear"), object_spec=kg.object_spec(GRAPH, "gear"),
        facts=kg.gripper_facts(GRAPH, "gear"), arm="floating", max_episode_steps=15,
    )


def test_the_mode_policy_is_the_actors_deterministic_action():
    a = actor()
    fast, slow = numpy_policy(a), as_numpy_policy(a)
    assert isinstance(fast, TanhMode)
    for obs in np.random.default_rng(1).normal(scale=3.0, size=(20, 15)).astype(np.float32):
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            assert np.array_equal(fast(obs), slow(obs))  # bitwise: the same trajectories
        assert np.all(np.abs(fast(obs)) <= 1.0)


def test_a_deterministic_actor_acts_through_its_network_with_the_same_actions():
    from kgad.algos.evaluation import NetAction
    from kgad.algos.offpolicy import deterministic_actor

    torch.manual_seed(2)
    a = deterministic_actor(15, 5, [16, 16])
    fast, slow = numpy_policy(a), as_numpy_policy(a)
    assert isinstance(fast, NetAction)  # so it can run in evaluation workers
    for obs in np.random.default_rng(1).normal(scale=3.0, size=(20, 15)).astype(np.float32):
        assert np.array_equal(fast(obs), slow(obs))


def test_a_policy_that_is_not_a_tanh_gaussian_keeps_the_tensordict_path():
    def zeros(td):
        td["action"] = torch.zeros(5)
        return td

    assert not isinstance(numpy_policy(zeros), TanhMode)
    assert np.array_equal(numpy_policy(zeros)(np.ones(15, dtype=np.float32)), np.zeros(5))


@pytest.mark.slow
def test_two_worker_processes_give_the_figures_of_one():
    a = actor(3)
    one = evaluate(make_env, a, episodes=2, grasps=3, seed=5, workers=1)
    two = evaluate(make_env, a, episodes=2, grasps=3, seed=5, workers=2, min_grasps_per_worker=1)
    assert two.workers == 2 and one.workers == 1
    assert two.metrics() == one.metrics()
    assert two.episode_rewards == one.episode_rewards and two.steps == one.steps


def test_the_verdict_says_when_attempts_were_cut_off_before_a_grasp_could_finish():
    from kgad.algos.evaluation import EvalResult
    from kgad.pipeline.summary import verdict

    cut = EvalResult(avg_reward=0.0, std_reward=0.0, success_rate=0.0, lift_rate=0.0, episode_rewards=[0.0],
                     steps=80, grasps=2)  # 2 attempts, 40 steps each: both ran to the limit
    assert "cut off at budget.max_episode_steps=40 control steps" in verdict(cut, False, skill=False, step_limit=40)
    ended = EvalResult(avg_reward=0.0, std_reward=0.0, success_rate=0.0, lift_rate=0.0, episode_rewards=[0.0],
                       steps=79, grasps=2)  # one attempt ended before the limit: the policy's failure
    assert "cut off" not in verdict(ended, False, skill=False, step_limit=40)
    assert "cut off" not in verdict(cut, False, skill=True, step_limit=40)  # a skill attempt runs its sequence
