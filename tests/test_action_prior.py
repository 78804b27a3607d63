"""The action_prior mechanism: the graph's grasp strategy, the base controller it drives, and the
residual environment a policy corrects."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest
import torch

from kgad import kg
from kgad.design import Design
from kgad.envs import GraspEnv
from kgad.envs.residual import ResidualAction
from kgad.envs.scripted import ScriptedGrasp
from kgad.facts import GRASP_PHASES, LIFT_PHASES, GraspStrategy
from kgad.kg.graph import DEFAULT_PATH

CUBE_DESIGN = Design(length=0.06, force=80.0, friction=0.7, stroke=0.10)


def _variant(tmp_path: Path, *edits: tuple[str, str]) -> Path:
    """The shipped graph with ``(old, new)`` text edits of kgad.ttl (taxonomy.ttl as shipped)."""
    text = (DEFAULT_PATH / "kgad.ttl").read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    folder = tmp_path / "graph"
    folder.mkdir()
    (folder / "kgad.ttl").write_text(text)
    (folder / "taxonomy.ttl").write_text((DEFAULT_PATH / "taxonomy.ttl").read_text())
    return folder


def cube_env(design_length: float = CUBE_DESIGN.length, **kw) -> GraspEnv:
    graph = kg.load_graph()
    return GraspEnv(task="cube", design=CUBE_DESIGN.replace(length=design_length), object_spec=kg.object_spec(graph, "Cube"),
                    facts=kg.gripper_facts(graph, "Cube"), arm="floating", **kw)


# -- the strategy as graph facts ------------------------------------------------------------------


def test_every_task_object_gets_a_pick_and_place_strategy_from_the_graph():
    graph = kg.load_graph()
    for name in kg.task_names(graph):
        strategy = kg.grasp_strategy(graph, name)
        assert strategy.phases == GRASP_PHASES and strategy.place
        assert strategy.squeeze_steps >= 1 and isinstance(strategy.squeeze_steps, int)


def test_a_setting_comes_from_the_graph(tmp_path):
    folder = _variant(tmp_path, ('kgad:settingName "min_tip_height" ; kgad:settingValue "0.008"',
                                 'kgad:settingName "min_tip_height" ; kgad:settingValue "0.02"'))
    assert kg.grasp_strategy(kg.load_graph(folder), "Cube").min_tip_height == 0.02


def test_an_objects_own_strategy_wins_over_the_grippers(tmp_path):
    """A lift-and-hold strategy linked from the cube: the cube gets it, the egg keeps the gripper's."""
    settings = {"gain": 0.6, "tolerance": 0.003, "yaw_tolerance": 0.01, "min_tip_height": 0.008,
                "palm_clearance": 0.005, "squeeze_steps": 4, "lift_speed": 0.5, "lift_ramp": 8,
                "touchdown_speed": 0.1, "release_steps": 2, "retreat_height": 0.02}
    stated = " , ".join(f'[ a kgad:StrategySetting ; kgad:settingName "{k}" ; kgad:settingValue "{v}"^^xsd:double ]'
                        for k, v in settings.items())
    phases = "\n".join(f'kgad:Cube{p.title()} a kgad:GraspPhase ; kgad:phaseName "{p}" ; kgad:phaseOrder {i + 1} .'
                        for i, p in enumerate(GRASP_PHASES[:LIFT_PHASES]))
    own = f"""
kgad:Cube kgad:graspStrategy kgad:CubeLiftStrategy .
kgad:CubeLiftStrategy a kgad:GraspStrategy ;
    kgad:hasPhase {", ".join(f"kgad:Cube{p.title()}" for p in GRASP_PHASES[:LIFT_PHASES])} .
{phases}
kgad:CubeAlign kgad:setting {stated} .
"""
    folder = _variant(tmp_path)
    (folder / "cube_strategy.ttl").write_text((DEFAULT_PATH / "kgad.ttl").read_text().split("<https://kgad.dev/ontology>")[0] + own)
    graph = kg.load_graph(folder)
    cube = kg.grasp_strategy(graph, "Cube")
    assert cube.phases == GRASP_PHASES[:LIFT_PHASES] and not cube.place
    assert (cube.release_steps, cube.touchdown_speed, cube.lift_speed) == (2, 0.1, 0.5)
    assert kg.grasp_strategy(graph, "Egg").place


@pytest.mark.parametrize(
    "edit, message",
    [
        (('kgad:settingName "squeeze_steps" ; kgad:settingValue "4"', 'kgad:settingName "squeze_steps" ; kgad:settingValue "4"'),
         r"setting 'squeze_steps' is not a strategy setting; allowed: gain, "),
        (('kgad:settingName "squeeze_steps" ; kgad:settingValue "4"', 'kgad:settingName "squeeze_steps" ; kgad:settingValue "2.5"'),
         r"squeeze_steps=2.5 is not allowed: it must be an integer >= 1"),
        (('kgad:phaseName "lift" ; kgad:phaseOrder 4', 'kgad:phaseName "lift" ; kgad:phaseOrder 9'),
         r"phases align, descend, close, carry, lower, release, retreat, lift are not allowed: either align, "),
        (('kgad:settingName "retreat_height" ; kgad:settingValue "0.05"', 'kgad:settingName "gain" ; kgad:settingValue "0.05"'),
         r"states setting 'gain' twice"),
    ],
)
def test_a_malformed_strategy_is_refused_naming_what_is_wrong(tmp_path, edit, message):
    graph = kg.load_graph(_variant(tmp_path, edit))
    with pytest.raises(kg.GraphError, match=message):
        kg.grasp_strategy(graph, "Cube")


def test_shacl_refuses_a_phase_without_its_order_and_a_setting_without_a_value(tmp_path):
    folder = _variant(tmp_path, ('kgad:phaseName "carry" ; kgad:phaseOrder 5 ;', 'kgad:phaseName "carry" ;'),
                      ('kgad:settingName "lift_ramp" ; kgad:settingValue "8"^^xsd:double', 'kgad:settingName "lift_ramp"'))
    with pytest.raises(kg.ShapeError) as err:
        kg.load_graph(folder)
    assert "a grasp phase needs one kgad:phaseOrder" in str(err.value)
    assert "a strategy setting needs one kgad:settingValue" in str(err.value)


# -- the base controller follows the strategy ----------------------------------------------------


def closing_tip_height(strategy: GraspStrategy, seed: int = 1) -> float:
    """The fingertips' height above the table when the base controller starts to close [m], with
    fingers long enough (0.10 m) to reach the table past the cube (0.08 m)."""
    env = cube_env(design_length=0.10)
    try:
        obs, _ = env.reset(seed=seed)
        policy = ScriptedGrasp.for_env(env, strategy)
        for _ in range(80):
            obs, *_ = env.step(policy(obs))
            if policy.phase_name == "close":
                return float(obs[2]) - env.tcp_above_tip - env.task.top + env.object_spec.height
        raise AssertionError("the base controller never closed")
    finally:
        env.close()


def test_the_grasp_height_follows_the_strategys_setting():
    import dataclasses

    shipped = kg.grasp_strategy(kg.load_graph(), "Cube")
    low = closing_tip_height(shipped)
    high = closing_tip_height(dataclasses.replace(shipped, min_tip_height=0.03))
    assert low == pytest.approx(shipped.min_tip_height, abs=0.004)
    assert high == pytest.approx(0.03, abs=0.004)
    # a finger too short to reach min_tip_height past the cube: the palm clearance binds instead
    env = cube_env()
    top = env.object_spec.height
    env.close()
    assert shipped.min_tip_height < top + shipped.palm_clearance - CUBE_DESIGN.length


# -- the residual environment ------------------------------------------------------------------


def test_zero_correction_is_the_base_controller_alone_and_a_correction_moves_the_target():
    strategy = kg.grasp_strategy(kg.load_graph(), "Cube")
    bare, resid = cube_env(), ResidualAction(cube_env(), strategy, scale=0.3)
    try:
        obs, _ = bare.reset(seed=4)
        robs, _ = resid.reset(seed=4)
        policy = ScriptedGrasp.for_env(bare, strategy)
        for _ in range(40):
            obs, r, *_ = bare.step(policy(obs))
            robs, rr, *_ = resid.step(np.zeros(5, dtype=np.float32))
            assert np.array_equal(obs, robs) and r == rr
        target = resid.unwrapped._target.copy()
        base_action = copy.deepcopy(resid.base)(robs)  # what the base proposes now (a copy: its phase machine stays)
        resid.step(np.array([0, 0, 1, 0, 0], dtype=np.float32))
        moved = resid.unwrapped._target - target
        # the executed step is the base's plus 0.3 of the full step upwards
        assert moved[2] == pytest.approx(min(1.0, base_action[2] + 0.3) * resid.unwrapped.max_delta, abs=1e-6)
    finally:
        bare.close()
        resid.close()


@pytest.mark.parametrize("scale", [0.0, -0.1, 1.5])
def test_a_residual_scale_outside_0_1_is_refused(scale):
    env = cube_env()
    try:
        with pytest.raises(ValueError, match=r"kg_prior.residual_scale=.* it must be in \(0, 1\]"):
            ResidualAction(env, kg.grasp_strategy(kg.load_graph(), "Cube"), scale)
    finally:
        env.close()


def test_the_switch_puts_the_base_controller_in_both_the_training_and_the_evaluation_env(typed_cfg):
    from kgad.pipeline.envs import EVAL, TRAIN, make_env_factory
    from kgad.pipeline.identity import tags_of
    from kgad.pipeline.resolve import resolve_cell

    for on in (True, False):
        cfg = typed_cfg("task=cube", "env=control", "sim.arm=floating", f"kg_prior.action_prior={str(on).lower()}")
        res = resolve_cell(cfg)
        for purpose in (TRAIN, EVAL):
            env = make_env_factory(cfg, res, purpose)()
            try:
                assert isinstance(env, ResidualAction) is on
            finally:
                env.close()
        assert tags_of(cfg)["kg_prior.action_prior"] is on
        assert ("action_prior" in str(tags_of(cfg)["mechanisms"])) is on


def test_the_learners_start_with_a_correction_near_zero():
    from kgad.algos.collect import TorchRLEnv
    from kgad.algos.evaluation import numpy_policy
    from kgad.algos.offpolicy import deterministic_actor
    from kgad.algos.ppo import build_actor

    torch.manual_seed(0)
    env = TorchRLEnv(cube_env)()
    try:
        stochastic = build_actor(15, 5, [64, 64], env.action_spec)
        deterministic = deterministic_actor(15, 5, [64, 64])
        with torch.no_grad():
            stochastic(env.reset())
            deterministic(env.reset())
        obs = np.random.default_rng(0).normal(scale=1.0, size=(20, 15)).astype(np.float32)
        for actor in (stochastic, deterministic):
            act = numpy_policy(actor)
            assert max(float(np.abs(act(o)).max()) for o in obs) < 0.05
    finally:
        env.close()
