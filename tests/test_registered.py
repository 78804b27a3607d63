"""The registered ids: ``gymnasium.make(ID)`` builds the graph's design with no arguments, takes the
task and design values as keywords, refuses unknown ones, and passes gymnasium's and TorchRL's
checkers headless."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from kgad import kg
from kgad.envs import ENV_IDS, REGISTRY
from kgad.envs.skill import CHOICES


def test_both_levels_registered_with_their_step_limits():
    assert ENV_IDS == ("kgad/Grasp-v0", "kgad/GraspSkill-v0")
    for env_id, (_, steps) in REGISTRY.items():
        assert gymnasium.spec(env_id).max_episode_steps == steps


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_with_defaults_passes_gymnasium_check_env(env_id):
    env = gymnasium.make(env_id, arm="floating")  # floating: the same checks, a quicker attempt
    try:
        check_env(env.unwrapped)  # headless: no GUI is opened (render_mode None)
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert isinstance(info["is_success"], bool) and info["is_success"] == info["success"]
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_builds_a_feasible_graph_design_with_keyword_overrides(env_id):
    env = gymnasium.make(env_id, task="egg", arm="floating", force=4.0)
    try:
        inner = env.unwrapped
        base = getattr(inner, "inner", inner)  # the skill env runs its attempts on a control-level env
        assert base.task_name == "egg" and base.design.force == 4.0
        for name, bound in kg.design_bounds(kg.load_graph(), "egg", base.design).items():
            assert bound.lower <= getattr(base.design, name) <= bound.upper, name
    finally:
        env.close()


def test_skill_action_is_the_grasps_free_choices_and_an_episode_one_attempt():
    env = gymnasium.make("kgad/GraspSkill-v0", arm="floating", action_prior=True)
    try:
        assert env.action_space.shape == (len(CHOICES),)
        env.reset(seed=0)
        _, _, terminated, truncated, info = env.step(np.zeros(len(CHOICES), dtype=np.float32))
        assert terminated and not truncated and info["attempt_end"]
        assert info["success"], "the graph's design at the prior's own choices grasps the cube"
    finally:
        env.close()


def test_make_refuses_an_unknown_keyword_and_an_infeasible_design():
    with pytest.raises(TypeError, match="unexpected keyword argument 'colour'"):
        gymnasium.make("kgad/Grasp-v0", colour="red")
    with pytest.raises(Exception, match="force"):
        gymnasium.make("kgad/Grasp-v0", task="egg", force=90.0)  # crushes the egg: outside the graph's bounds


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_torchrl_check_env_specs_on_registered_id(env_id):
    from torchrl.envs import GymEnv
    from torchrl.envs.utils import check_env_specs

    env = GymEnv(env_id, arm="floating")
    try:
        check_env_specs(env, seed=0)
    finally:
        env.close()
