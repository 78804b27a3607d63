"""Evaluation of a trained policy on fresh seeded episodes (paper section 3.4).

An evaluation *episode* is ``grasps`` grasp attempts (environment episodes) whose rewards are
summed; the result averages over ``episodes`` of them. The policy acts deterministically (the mode).
The reward is split by its groups (:data:`kgad.envs.reward.TASK_TERMS`, ``DESIGN_TERMS``,
``EFFORT_TERMS``) so an optimum can be attributed to the physics or to the design cost.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from kgad.envs.reward import DESIGN_TERMS, EFFORT_TERMS, TASK_TERMS


def physics_time(env: gym.Env) -> float:
    """Seconds the environment has spent inside the physics engine (0 if it does not say)."""
    return float(getattr(env.unwrapped, "physics_time", 0.0))


def as_numpy_policy(policy: Callable[[TensorDict], TensorDict]) -> Callable[[np.ndarray], np.ndarray]:
    """``obs -> action`` with the policy's deterministic action (its mode), for plain gym loops."""

    def act(obs: np.ndarray) -> np.ndarray:
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            td = TensorDict({"observation": torch.as_tensor(obs, dtype=torch.float32)}, batch_size=[])
            return policy(td)["action"].numpy()

    return act


#: Evaluation seeds start here, far from any training seed.
EVAL_SEED_OFFSET = 1_000_003


@dataclass
class EvalResult:
    """Evaluation figures of one cell."""

    avg_reward: float  #: mean over episodes of the summed reward of their grasps.
    std_reward: float  #: standard deviation of that sum across episodes.
    success_rate: float  #: fraction of grasp attempts that succeeded.
    lift_rate: float  #: fraction of grasp attempts that lifted the object to height.
    task_reward: float = 0.0  #: mean over episodes of the summed task terms (what the grasps achieved).
    design_cost: float = 0.0  #: mean over episodes of the summed design-only terms.
    action_cost: float = 0.0  #: mean over episodes of the summed action cost.
    damage_rate: float = 0.0  #: fraction of grasp attempts that damaged the object.
    slip_rate: float = 0.0  #: fraction of grasped attempts that slipped beyond max_slip or dropped the object.
    peak_force: float = 0.0  #: mean over attempts of the episode's peak contact force on the object [N].
    episode_rewards: list[float] = field(default_factory=list)
    steps: int = 0  #: control steps taken.
    wall_time: float = 0.0
    physics_time: float = 0.0

    def metrics(self) -> dict[str, float]:
        """The run contract's evaluation metrics."""
        return {
            "eval/avg_reward": self.avg_reward,
            "eval/std_reward": self.std_reward,
            "eval/task_reward": self.task_reward,
            "eval/design_cost": self.design_cost,
            "eval/action_cost": self.action_cost,
            "eval/success_rate": self.success_rate,
            "eval/lift_rate": self.lift_rate,
            "eval/damage_rate": self.damage_rate,
            "eval/slip_rate": self.slip_rate,
            "eval/peak_force": self.peak_force,
        }


def evaluate(
    make_env: Callable[[], gym.Env],
    policy: Callable[[TensorDict], TensorDict],
    *,
    episodes: int,
    grasps: int,
    seed: int,
) -> EvalResult:
    """Run the policy on ``episodes x grasps`` fresh grasp attempts seeded from ``seed``.

    ``policy`` maps a TensorDict with ``"observation"`` to one with ``"action"``; if it has a
    ``reset()`` it is called before every grasp attempt.
    """
    env = make_env()
    start = time.perf_counter()
    physics0 = physics_time(env)
    max_slip = float(env.unwrapped.task.success.max_slip)  # type: ignore[attr-defined]
    groups = {"task": TASK_TERMS, "design": DESIGN_TERMS, "action": EFFORT_TERMS}
    sums: list[float] = []
    parts: dict[str, list[float]] = {k: [] for k in groups}
    successes = lifts = damages = slips = grasped = steps = 0
    peak = 0.0
    act = as_numpy_policy(policy)
    reset = getattr(policy, "reset", None)  # a stateful policy (a scripted controller) restarts per grasp
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        for ep in range(episodes):
            total = 0.0
            part = dict.fromkeys(groups, 0.0)
            for g in range(grasps):
                obs, _ = env.reset(seed=seed + EVAL_SEED_OFFSET + ep * grasps + g)
                if callable(reset):
                    reset()
                done = False
                info: dict = {}
                while not done:
                    obs, reward, terminated, truncated, info = env.step(act(obs))
                    total += float(reward)
                    terms = info["reward_terms"]
                    for key, names in groups.items():
                        part[key] += sum(terms[n] for n in names)
                    steps += 1
                    done = terminated or truncated
                successes += bool(info["success"])
                lifts += bool(info["lifted"])
                damages += bool(info["damaged"])
                if info["steps_to_grasp"] > 0:
                    grasped += 1
                    slips += bool(info["dropped"] or info["slip"] > max_slip)
                peak += float(info["peak_force"])
            sums.append(total)
            for key in groups:
                parts[key].append(part[key])
    physics = physics_time(env) - physics0
    env.close()
    n = max(1, episodes * grasps)
    return EvalResult(
        avg_reward=float(np.mean(sums)),
        std_reward=float(np.std(sums)),
        success_rate=successes / n,
        lift_rate=lifts / n,
        task_reward=float(np.mean(parts["task"])),
        design_cost=float(np.mean(parts["design"])),
        action_cost=float(np.mean(parts["action"])),
        damage_rate=damages / n,
        slip_rate=slips / max(1, grasped),
        peak_force=peak / n,
        episode_rewards=sums,
        wall_time=time.perf_counter() - start,
        physics_time=physics,
        steps=steps,
    )
