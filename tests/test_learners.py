"""Each learner solves a tiny analytic task with a known optimum, through the one training entry
(:func:`kgad.algos.train`) and the one evaluation path."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from kgad.algos import LEARNERS, train
from kgad.algos.evaluation import numpy_policy
from kgad.envs.pointmass import STEPS, PointMass


def final_distance(actor, episodes: int = 20) -> float:
    act, env, out = numpy_policy(actor), PointMass(), []
    for seed in range(episodes):
        obs, _ = env.reset(seed=10_000 + seed)
        for _ in range(STEPS):
            obs, *_ = env.step(act(obs))
        out.append(abs(float(obs[0])))
    return float(np.mean(out))


def thirds(curve: str, result) -> list[float]:
    """The mean of a training curve over its first, middle and last third of points."""
    values = [v for _, v in result.curves[curve]]
    return [float(np.mean(part)) for part in np.array_split(values, 3)]


#: per learner: its algo config overrides for this task, and the frames it gets
SETUPS = {
    "ppo": ({"lr": 3e-3, "hidden_sizes": [32, 32], "minibatch_size": 64, "num_epochs": 8}, 6144, 256),
    "sac": ({"hidden_sizes": [32, 32], "init_random_frames": 200, "batch_size": 64, "lr_actor": 1e-3,
             "lr_critic": 1e-3, "lr_alpha": 1e-3, "gamma": 0.9}, 1500, 100),
    "td3": ({"hidden_sizes": [32, 32], "init_random_frames": 200, "batch_size": 64, "lr_actor": 1e-3,
             "lr_critic": 1e-3, "gamma": 0.9}, 1500, 100),
    "ddpg": ({"hidden_sizes": [32, 32], "init_random_frames": 200, "batch_size": 64, "lr_actor": 1e-3,
              "lr_critic": 1e-3, "gamma": 0.9}, 1500, 100),
}


@pytest.mark.parametrize("name", LEARNERS)
def test_each_learner_drives_the_point_mass_to_its_target(name):
    overrides, frames, batch = SETUPS[name]
    result = train(PointMass, {"name": name, **overrides}, total_frames=frames, frames_per_batch=batch, seed=0,
                   progress=False)
    assert result.frames == frames and result.gradient_steps > 0
    untrained = train(PointMass, {"name": name, **overrides}, total_frames=batch, frames_per_batch=batch, seed=0,
                      progress=False)
    assert final_distance(result.actor) < 0.1 < final_distance(untrained.actor)
    assert all(0.0 <= v <= 1.0 for _, v in result.curves["train/success_rate"])
    if name in ("td3", "ddpg"):  # the point mass's best actions lie inside the bounds
        assert result.curves["train/actor_saturation"][-1][1] < 0.5


def test_actor_stats_count_the_actions_at_the_tanh_bounds():
    import torch

    from kgad.algos.offpolicy import actor_stats, deterministic_actor

    net = deterministic_actor(3, 4, [8], "tanh").module
    obs = torch.randn(32, 3)
    assert actor_stats(net, obs)["actor_saturation"] == 0.0  # it starts near zero
    with torch.no_grad():
        net[0][-1].bias[:2] = torch.tensor([50.0, -50.0])  # two of the four components pushed onto a bound
    stats = actor_stats(net, obs)
    assert stats["actor_saturation"] == pytest.approx(0.5)
    assert stats["actor_action_0"] == pytest.approx(1.0) and stats["actor_action_1"] == pytest.approx(-1.0)
    assert abs(stats["actor_action_2"]) < 0.5


def test_inverted_gradients_shrink_towards_a_bound_and_reverse_beyond_it():
    """Hausknecht & Stone's rule on three outputs: 0.5 pushed up (room 0.25 of the range left),
    0.5 pushed down (0.75 left), 1.5 pushed up beyond the bound (reversed: back inside)."""
    import torch

    from kgad.algos.offpolicy import InvertedBound

    x = torch.tensor([0.5, 0.5, 1.5], requires_grad=True)
    out = InvertedBound()(x)
    assert out.tolist() == [0.5, 0.5, 1.0]  # clamped to the bounds
    out.backward(torch.tensor([-1.0, 1.0, -1.0]))  # the loss's gradient: descent raises, lowers, raises
    assert x.grad.tolist() == pytest.approx([-0.25, 0.75, 0.25])


@pytest.mark.parametrize("bound", ["invert", "tanh"])
def test_a_deterministic_actor_stays_in_bounds_and_leaves_one_with_inverted_gradients(bound):
    """Pushed up to the bound for 200 Adam steps, then down: with inverted gradients the actor
    comes back (its gradient holds at the bound); with a tanh it stays (the gradient vanishes)."""
    import torch

    from kgad.algos.offpolicy import deterministic_actor

    torch.manual_seed(0)
    net = deterministic_actor(2, 1, [16], bound).module
    obs = torch.randn(64, 2)
    optim = torch.optim.Adam(net.parameters(), lr=0.05)
    for sign in (-1.0, 1.0):  # the loss sign*action: first raise the action, then lower it
        for _ in range(200):
            optim.zero_grad()
            (sign * net(obs)).mean().backward()
            optim.step()
        if sign < 0:
            assert float(net(obs).min()) > 0.99 and float(net(obs).abs().max()) <= 1.0
    lowered = float(net(obs).mean())
    assert (lowered < 0.0) if bound == "invert" else (lowered > 0.9)


@pytest.mark.parametrize("name", ["td3"])
def test_two_collection_workers_learn_with_the_weights_they_are_sent(name):
    """Frames collected by 2 worker processes: the policy still learns, and the workers act with
    the learner's new weights (their last batch's episodes end near the target, which a worker
    that kept the initial weights would not do). PPO with 2 workers: tests/test_normalize.py,
    where the workers must also act with the learner's normalisation statistics."""
    overrides, frames, batch = SETUPS[name]
    result = train(PointMass, {"name": name, **overrides}, total_frames=frames, frames_per_batch=batch, seed=0,
                   workers=2, progress=False)
    assert result.frames == frames
    assert final_distance(result.actor) < 0.1
    # the episodes the workers collect end at the target more often in the last third of training
    # than in the first: a worker that kept the initial weights would stay at the random rate
    early, _, late = thirds("train/success_rate", result)
    assert late >= early + 0.3


def test_an_unknown_learner_is_refused_naming_the_allowed():
    with pytest.raises(ValueError, match="ppo, sac, td3, ddpg"):
        train(PointMass, {"name": "a2c"}, total_frames=8, frames_per_batch=8, seed=0)


@pytest.mark.parametrize("name", ["ppo", "sac"])
def test_the_same_seed_replays_the_same_training(name):
    overrides, _, batch = SETUPS[name]
    algo = {"name": name, **overrides} | ({"init_random_frames": batch // 2} if name != "ppo" else {})

    def run(seed: int):
        return train(PointMass, algo, total_frames=2 * batch, frames_per_batch=batch, seed=seed,
                     progress=False).curves["train/step_reward"]

    first = run(3)
    assert run(3) == first
    assert run(4) != first


def test_an_annealed_learning_rate_falls_linearly_to_one_update_s_share_and_reaches_the_optimizer():
    """anneal_lr: update k of K steps with lr (1 - k / K), from lr down to lr / K; without it every
    update steps with lr. The optimizer's rate is what the curve records, and it changes what is learned."""
    overrides, _, batch = SETUPS["ppo"]

    def run(anneal: bool):
        return train(PointMass, {"name": "ppo", **overrides, "anneal_lr": anneal}, total_frames=4 * batch,
                     frames_per_batch=batch, seed=3, progress=False)

    annealed, constant = run(True), run(False)
    lr = overrides["lr"]
    assert [v for _, v in annealed.curves["train/lr"]] == pytest.approx([lr, 0.75 * lr, 0.5 * lr, 0.25 * lr])
    assert [v for _, v in constant.curves["train/lr"]] == pytest.approx([lr] * 4)
    # the first update is the same; the later, smaller steps leave different weights
    assert annealed.curves["train/loss_objective"][0] == constant.curves["train/loss_objective"][0]
    pairs = zip(annealed.actor.parameters(), constant.actor.parameters(), strict=True)
    assert any(not torch.equal(a, b) for a, b in pairs)


def test_ppo_logs_how_far_each_update_moves_the_policy_and_a_larger_rate_moves_it_further():
    """train/kl_approx and train/clip_fraction per batch (means over its gradient steps): the
    signs of an update that overshoots, which the loss curves alone do not show."""
    overrides, _, batch = SETUPS["ppo"]

    def run(lr: float):
        return train(PointMass, {"name": "ppo", **overrides, "lr": lr}, total_frames=3 * batch,
                     frames_per_batch=batch, seed=5, progress=False).curves

    small, large = run(1e-4), run(3e-2)
    for curves in (small, large):
        assert all(0.0 <= v <= 1.0 for _, v in curves["train/clip_fraction"])
        assert all(v <= 1.0 for _, v in curves["train/explained_variance"])
        assert len(curves["train/kl_approx"]) == 3

    def mean(curves, name: str) -> float:
        return float(np.mean([abs(v) for _, v in curves[name]]))

    assert mean(large, "train/kl_approx") > 10 * mean(small, "train/kl_approx")
    assert mean(large, "train/clip_fraction") > mean(small, "train/clip_fraction")


def test_a_target_kl_ends_an_updates_epochs_once_the_policy_has_moved_that_far():
    """target_kl: an update stops after the first epoch whose mean approximate KL exceeds it, so
    a rate that overshoots runs fewer epochs (train/epochs) and fewer gradient steps; without it
    (or with a target no epoch reaches) every update runs all its epochs."""
    overrides, _, batch = SETUPS["ppo"]

    def run(target: float | None):
        return train(PointMass, {"name": "ppo", **overrides, "lr": 3e-2, "target_kl": target}, total_frames=3 * batch,
                     frames_per_batch=batch, seed=5, progress=False)

    epochs = overrides["num_epochs"]
    full, never, early = run(None), run(1e9), run(1e-6)
    assert [v for _, v in full.curves["train/epochs"]] == [epochs] * 3
    assert [v for _, v in never.curves["train/epochs"]] == [epochs] * 3
    assert never.gradient_steps == full.gradient_steps
    assert [v for _, v in early.curves["train/epochs"]] == [1] * 3  # every epoch moves it by more than 1e-6
    assert early.gradient_steps == full.gradient_steps // epochs
