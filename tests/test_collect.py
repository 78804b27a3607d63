"""The collection path's bookkeeping: physics seconds per batch from the workers' cumulative
clocks, and a collector's bad settings refused before any process starts."""

from __future__ import annotations

import pytest
import torch
from tensordict import TensorDict

from kgad.algos.collect import PHYSICS_KEY, PhysicsClock, TorchRLEnv, make_collector
from kgad.envs.pointmass import PointMass


def batch(start: list[float], cumulative: list[list[float]]) -> TensorDict:
    """A collected batch: per worker (row), the clock at each step's observation and after it."""
    after = torch.tensor(cumulative, dtype=torch.float64)
    before = torch.cat([torch.tensor(start, dtype=torch.float64)[:, None], after[:, :-1]], dim=1)
    return TensorDict({PHYSICS_KEY: before, "next": TensorDict({PHYSICS_KEY: after}, batch_size=after.shape)},
                      batch_size=after.shape)


def test_physics_per_batch_sums_each_workers_advance_since_its_last_batch():
    clock = PhysicsClock()
    # two workers; worker 0 spends 0.1 s per step, worker 1 0.2 s, from clocks at 1.0 and 5.0
    first = batch([1.0, 5.0], [[1.1, 1.2, 1.3], [5.2, 5.4, 5.6]])
    assert clock.batch(first) == pytest.approx(0.3 + 0.6)
    second = batch([1.3, 5.6], [[1.4, 1.5, 1.6], [5.8, 6.0, 6.2]])
    assert clock.batch(second) == pytest.approx(0.3 + 0.6)


def test_physics_of_a_one_worker_batch():
    clock = PhysicsClock()
    one = batch([2.0], [[2.5, 3.0]])[0]  # a 1-D batch, as a single in-process collector yields
    assert clock.batch(one) == pytest.approx(1.0)


@pytest.mark.parametrize(("workers", "frames", "match"), [
    (0, 8, r"budget.train_workers=0 is not allowed: it must be an integer >= 1"),
    (3, 8, r"budget.frames_per_batch=8 is not allowed: it must be a multiple of budget.train_workers=3"),
])
def test_bad_collector_settings_are_refused_naming_the_key(workers, frames, match):
    with pytest.raises(ValueError, match=match):
        make_collector(TorchRLEnv(PointMass), None, workers=workers, frames_per_batch=frames,  # type: ignore[arg-type]
                       total_frames=frames, seed=0)


def test_the_torchrl_env_reads_physics_time_and_success_from_info():
    env = TorchRLEnv(PointMass)()
    td = env.rollout(25, break_when_any_done=False)
    assert td["next", PHYSICS_KEY].dtype == torch.float64
    assert td["next", "success"].dtype == torch.bool
    # success is only possible at an episode's last step (the point mass reports it then)
    assert not td["next", "success"][~td["next", "done"].squeeze(-1)].any()


class TimedPointMass(PointMass):
    """The point mass with a physics clock that advances 0.5 s per step."""

    physics_time = 0.0

    def step(self, action):
        self.physics_time += 0.5
        return super().step(action)


def test_the_training_env_reports_the_envs_physics_clock_without_changing_its_info():
    env = TorchRLEnv(TimedPointMass)()
    td = env.rollout(4, break_when_any_done=False)
    assert td["next", PHYSICS_KEY].tolist() == [0.5, 1.0, 1.5, 2.0]
    assert PhysicsClock().batch(td) == pytest.approx(2.0)
    _, info = TimedPointMass().reset(seed=0)
    assert PHYSICS_KEY not in info  # the env's own info stays free of wall-clock readings
