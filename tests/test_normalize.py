"""Observation normalisation (algo.obs_norm): the running moments, and PPO with it."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest
import torch

from kgad.algos import train
from kgad.algos.evaluation import numpy_policy
from kgad.algos.normalize import ObsNorm
from kgad.envs.pointmass import STEPS, PointMass


def test_the_running_moments_are_those_of_all_observations_so_far():
    rng = np.random.default_rng(0)
    batches = [rng.normal(loc, scale, size=(n, 3)) for loc, scale, n in ((0, 1, 5), (10, 3, 50), (-4, 0.5, 17))]
    norm = ObsNorm(3)
    for b in batches:
        norm.update(torch.as_tensor(b, dtype=torch.float32))
    every = np.concatenate(batches)
    assert float(norm.count) == len(every)
    np.testing.assert_allclose(norm.running_mean.numpy(), every.mean(0), rtol=1e-5)
    np.testing.assert_allclose(norm.running_var.numpy(), every.var(0), rtol=1e-4)
    z = norm(torch.as_tensor(every, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(z.mean(0), 0.0, atol=1e-4)
    np.testing.assert_allclose(z.std(0), 1.0, atol=1e-3)


def test_a_fresh_normaliser_passes_observations_through_and_clips():
    norm = ObsNorm(2, clip=5.0)
    assert torch.allclose(norm(torch.tensor([0.3, -2.0])), torch.tensor([0.3, -2.0]))
    assert norm(torch.tensor([100.0, -100.0])).tolist() == [5.0, -5.0]


def final_distance(actor, make_env, episodes: int = 20) -> float:
    act, env, out = numpy_policy(actor), make_env(), []
    for seed in range(episodes):
        obs, _ = env.reset(seed=10_000 + seed)
        for _ in range(STEPS):
            obs, *_ = env.step(act(obs))
        out.append(abs(float(env.x)))
    return float(np.mean(out))


@pytest.mark.parametrize("workers", [2])
def test_ppo_with_obs_norm_learns_from_observations_in_millimetres(workers):
    """x observed in mm (1000x): PPO with the normaliser drives it to the target; with 2 workers the
    statistics travel with the weights (a worker acting on raw millimetres with a policy trained on
    normalised inputs would not end near the target)."""
    make_env = partial(PointMass, obs_scale=1000.0)
    algo = {"name": "ppo", "lr": 3e-3, "hidden_sizes": [32, 32], "minibatch_size": 64, "num_epochs": 8,
            "obs_norm": True, "init_std": 1.0}  # a plain task: explore the whole range
    result = train(make_env, algo, total_frames=6144, frames_per_batch=256, seed=0, workers=workers, progress=False)
    norm = result.actor.module[0].module[0]
    assert isinstance(norm, ObsNorm) and float(norm.count) == 6144
    assert 300 < float(norm.running_var.sqrt().mean()) < 1000  # the statistics are the mm-scale ones
    assert final_distance(result.actor, make_env) < 0.1
    late = [v for _, v in result.curves["train/success_rate"]][-5:]
    assert np.mean(late) > 0.5
