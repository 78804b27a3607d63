"""Each learner solves a tiny analytic task with a known optimum, through the one training entry
(:func:`kgad.algos.train`) and the one evaluation path."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from kgad.algos import LEARNERS, train
from kgad.algos.evaluate import numpy_policy

STEPS = 20


class PointMass(gym.Env):
    """A point on a line, x in [-1, 1], moved by the action: x += 0.1 a, a in [-1, 1]. Reward -|x|
    per step, 20 steps from x ~ U(-1, 1). The optimum drives x to 0 (within 10 steps from anywhere)
    and holds it: the final |x| is 0, against ~0.5 for a random policy."""

    observation_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = float(self.np_random.uniform(-1, 1)), 0
        return np.array([self.x], dtype=np.float32), {}

    def step(self, action):
        self.x = float(np.clip(self.x + 0.1 * float(np.clip(action[0], -1, 1)), -1, 1))
        self.t += 1
        return np.array([self.x], dtype=np.float32), -abs(self.x), False, self.t >= STEPS, {}


def final_distance(actor, episodes: int = 20) -> float:
    act, env, out = numpy_policy(actor), PointMass(), []
    for seed in range(episodes):
        obs, _ = env.reset(seed=10_000 + seed)
        for _ in range(STEPS):
            obs, *_ = env.step(act(obs))
        out.append(abs(float(obs[0])))
    return float(np.mean(out))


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


def test_an_unknown_learner_is_refused_naming_the_allowed():
    with pytest.raises(ValueError, match="ppo, sac, td3, ddpg"):
        train(PointMass, {"name": "a2c"}, total_frames=8, frames_per_batch=8, seed=0)
