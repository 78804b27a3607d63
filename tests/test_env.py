"""The grasp environment: API checks (gymnasium, TorchRL), determinism, observation and reward,
in both arm modes (the KUKA iiwa and the floating gripper)."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from kgad import kg
from kgad.design import Bound, Design
from kgad.envs import GraspEnv, RewardConfig
from kgad.envs.reward import TERM_NAMES, constraint_penalty, design_cost, geometric_feasibility
from kgad.envs.task import TaskThresholds
from kgad.facts import ObjectSpec
from kgad.mechanics import tip_deflection

ARMS = ("kuka", "floating")

SPECS = {
    "cube": ObjectSpec("Cube", "box", (0.08, 0.08, 0.08), 1.5),
    "egg": ObjectSpec("Egg", "ellipsoid", (0.055, 0.042, 0.042), 0.054, damage_force=25.0),
    "gear": ObjectSpec("Gear", "gear", (0.04, 0.04, 0.02), 0.2, teeth=34, tooth_height=0.0025),
}
DESIGNS = {
    "cube": Design(length=0.06, force=80.0, friction=0.5, stroke=0.10),
    "egg": Design(length=0.05, force=5.0, friction=0.8, stroke=0.06),
    "gear": Design(length=0.04, force=10.0, friction=0.6, stroke=0.06),
}


#: the shipped graph's gripper facts for each task's object
FACTS = {task: kg.gripper_facts(kg.load_graph(), task) for task in SPECS}


def bounds_for(design: Design) -> dict[str, Bound]:
    """Feasible ranges around a design (the design sits inside each)."""
    out = {}
    for name in ("length", "force", "friction", "stroke"):
        v = getattr(design, name)
        out[name] = Bound(name, 0.5 * v, 2.0 * v, "test lower", "test upper")
    return out


def make(task: str = "cube", **kwargs) -> GraspEnv:
    kwargs.setdefault("design", DESIGNS[task])
    kwargs.setdefault("object_spec", SPECS[task])
    kwargs.setdefault("facts", FACTS[task])
    kwargs.setdefault("cost_ranges", bounds_for(kwargs["design"]))
    return GraspEnv(task=task, **kwargs)


@pytest.mark.parametrize("arm", ARMS)
@pytest.mark.parametrize("task", ["cube", "egg", "gear"])
def test_gymnasium_check_env(task, arm):
    env = make(task, arm=arm, render_mode="rgb_array" if task == "cube" else None)
    try:
        check_env(env.unwrapped)
    finally:
        env.close()


def test_torchrl_check_env_specs():
    from torchrl.envs import GymWrapper
    from torchrl.envs.utils import check_env_specs

    env = make("cube")
    wrapped = GymWrapper(env)
    try:
        check_env_specs(wrapped, seed=0)
        td = wrapped.rollout(5)
        assert td["observation"].shape == (5, 15)
    finally:
        wrapped.close()


def _rollout(env: GraspEnv, seed: int, n: int = 50) -> np.ndarray:
    rng = np.random.default_rng(1234)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n - 1):
        a = rng.uniform(-1.0, 1.0, size=5).astype(np.float32)
        obs, _, term, trunc, _ = env.step(a)
        out.append(obs)
        if term or trunc:
            obs, _ = env.reset()
    return np.stack(out)


@pytest.mark.parametrize("arm", ARMS)
def test_seed_determinism(arm):
    env = make("cube", arm=arm)
    other = make("cube", arm=arm)
    try:
        a = _rollout(env, seed=7)
        b = _rollout(env, seed=7)  # same instance, reset again
        c = _rollout(other, seed=7)  # fresh instance
        d = _rollout(env, seed=8)
        assert np.array_equal(a, b)
        assert np.array_equal(a, c)
        assert not np.allclose(a, d)
        assert not np.allclose(a[0, 7:13], d[0, 7:13])  # the object's pose is drawn from the seed
    finally:
        env.close()
        other.close()


@pytest.mark.parametrize("arm", ARMS)
def test_reset_observation_layout(arm):
    design = DESIGNS["cube"]
    area = (-0.03, 0.03, -0.02, 0.02)
    env = make("cube", area=area, arm=arm)
    try:
        for seed in range(5):
            obs, info = env.reset(seed=seed)
            u = env.unwrapped
            assert np.allclose(obs[0:3], u.pregrasp, atol=2e-3)  # TCP at the pre-grasp pose
            assert np.allclose(obs[3:6], 0.0)
            assert obs[6] == pytest.approx(design.stroke, abs=1e-6)  # fully open
            assert 0.55 + area[0] - 1e-6 <= obs[7] <= 0.55 + area[1] + 1e-6
            assert area[2] - 1e-6 <= obs[8] <= area[3] + 1e-6
            assert obs[9] == pytest.approx(u.object.rest_z, abs=2e-3)
            assert abs(obs[10]) < 1e-3 and abs(obs[11]) < 1e-3 and abs(obs[12]) <= u.task.yaw_range + 1e-6
            assert obs[13] == 0 and obs[14] == 0
            assert set(info) >= {
                "success",
                "lifted",
                "moved",
                "placed",
                "grasped",
                "object_height",
                "reward_terms",
                "slip",
                "rotation",
                "impact",
                "tilt",
                "peak_force",
                "damage",
                "feasible",
            }
            for key, value in info.items():  # plain values, ready for logging
                if key not in ("reward_terms", "phase"):
                    assert type(value) in (bool, float, int), (key, type(value))
            # fingertips a margin above the object's top, whatever the design
            tips = obs[2] - u.tcp_above_tip
            assert tips - (u.object.rest_z + 0.5 * SPECS["cube"].height) == pytest.approx(0.03, abs=2e-3)
    finally:
        env.close()


@pytest.mark.parametrize("arm", ARMS)
def test_action_moves_tcp_yaw_and_workspace_clip(arm):
    env = make("cube", arm=arm)
    try:
        obs, _ = env.reset(seed=0)
        z0, rel0 = obs[2], obs[12]
        for _ in range(10):
            obs, *_ = env.step(np.array([0, 0, 1, 0, -1], dtype=np.float32))
        assert obs[2] - z0 == pytest.approx(0.10, abs=0.01)
        for _ in range(3):  # wrist yaw +0.3 rad: the object's yaw relative to the jaws drops by it
            obs, *_ = env.step(np.array([0, 0, 0, 1, -1], dtype=np.float32))
        for _ in range(3):
            obs, *_ = env.step(np.array([0, 0, 0, 0, -1], dtype=np.float32))
        assert rel0 - obs[12] == pytest.approx(0.3, abs=0.02)
        for _ in range(20):  # the target yaw is clipped to +-pi/2
            obs, *_ = env.step(np.array([0, 0, 0, 1, -1], dtype=np.float32))
        assert env.unwrapped._yaw_target == pytest.approx(np.pi / 2)
        for _ in range(60):
            obs, *_ = env.step(np.array([1, 0, 0, 0, -1], dtype=np.float32))
        assert obs[0] <= env.unwrapped._ws_high[0] + 0.005
    finally:
        env.close()


def test_reward_terms_reported_and_summed():
    env = make("cube")
    try:
        env.reset(seed=0)
        rewards, infos = [], []
        for _ in range(3):
            _, r, _, _, info = env.step(np.array([0.1, 0, -0.1, 0, -1], dtype=np.float32))
            rewards.append(r)
            infos.append(info)
        for r, info in zip(rewards, infos, strict=True):
            terms = info["reward_terms"]
            assert tuple(terms) == TERM_NAMES
            assert r == pytest.approx(sum(terms.values()))
            assert terms["approach"] < 0 and terms["action"] < 0
        # design cost and feasibility: once, on the first step of an episode
        assert infos[0]["reward_terms"]["design"] < 0
        assert infos[0]["reward_terms"]["feasibility"] == RewardConfig().feasibility_reward
        assert infos[0]["feasible"] is True
        for later in infos[1:]:
            assert later["reward_terms"]["design"] == 0 and later["reward_terms"]["feasibility"] == 0
        env.reset(seed=1)
        _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
        assert info["reward_terms"]["design"] == pytest.approx(infos[0]["reward_terms"]["design"])
    finally:
        env.close()


def test_design_cost_and_constraint():
    cfg, th, facts = RewardConfig(), TaskThresholds(), FACTS["cube"]
    d = DESIGNS["cube"]
    b = bounds_for(d)
    base = design_cost(d, facts, b, cfg)
    assert -1.0 <= base < 0
    for name in ("length", "force", "friction", "stroke"):
        more = d.replace(**{name: getattr(d, name) * 1.5})
        assert design_cost(more, facts, b, cfg) < base, name
    outside = d.replace(length=b["length"].upper * 1.2)
    assert design_cost(outside, facts, b, cfg) < base - cfg.bounds_penalty
    empty = {"force": Bound("force", 10.0, 5.0, "a", "b")}
    assert design_cost(d, facts, empty, cfg) <= -cfg.bounds_penalty
    assert design_cost(d, facts, {}, cfg) == 0.0
    cube = SPECS["cube"]
    need = cube.mass * (9.81 + th.accel) * th.safety
    assert constraint_penalty(d.replace(force=1.01 * need / d.friction), cube, th, cfg) == 0.0
    weak = constraint_penalty(d.replace(force=0.5 * need / d.friction), cube, th, cfg)
    weaker = constraint_penalty(d.replace(force=0.2 * need / d.friction), cube, th, cfg)
    assert weaker < weak <= -cfg.constraint_penalty


def test_design_cost_charges_tip_deflection_beyond_the_tolerance():
    """A finger bending more than the gripper's tolerance costs deflection / tolerance - 1 on top."""
    cfg, facts = RewardConfig(), FACTS["cube"]
    ranges = {n: Bound(n, 0.0, 1000.0, "t", "t") for n in ("length",)}
    stiff = Design(length=0.05, force=80.0, friction=0.5, stroke=0.10)
    floppy = stiff.replace(length=0.20)
    delta = tip_deflection(40.0, 0.20, facts.finger_modulus, floppy.finger_width, floppy.finger_thickness)
    assert delta > facts.deflection_tolerance  # 0.95 mm > 0.1 mm
    linear = cfg.length_weight * (0.20 - 0.05) / 1000.0
    extra = design_cost(stiff, facts, ranges, cfg) - design_cost(floppy, facts, ranges, cfg) - linear
    assert extra == pytest.approx(delta / facts.deflection_tolerance - 1.0, rel=1e-9)


def test_constraint_penalty_applied_in_env():
    cfg = RewardConfig()
    weak = DESIGNS["cube"].replace(force=5.0)
    env = make("cube", design=weak, cost_ranges={})
    try:
        env.reset(seed=0)
        _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
        assert info["reward_terms"]["constraint"] <= -cfg.constraint_penalty
        assert info["reward_terms"]["design"] == 0.0  # no bounds, no design cost
    finally:
        env.close()


def test_physics_time_accumulates_across_resets():
    env = make("gear")
    try:
        env.reset(seed=0)
        assert env.physics_time == 0.0
        for _ in range(5):
            env.step(env.action_space.sample())
        t = env.physics_time
        assert t > 0
        env.reset(seed=1)
        assert env.physics_time == t
    finally:
        env.close()


def test_geometric_feasibility():
    cfg = TaskThresholds()
    cube, d = SPECS["cube"], DESIGNS["cube"]
    ok, need_s, need_l = geometric_feasibility(d, cube, cfg)
    assert ok
    assert need_s == pytest.approx(cube.grasp_width + 2 * cfg.clearance)
    assert need_l == pytest.approx(cfg.safety_distance + cfg.grasp_fraction * cube.height)
    assert not geometric_feasibility(d.replace(length=0.9 * need_l), cube, cfg)[0]
    assert not geometric_feasibility(d.replace(stroke=0.9 * need_s), cube, cfg)[0]


def test_short_finger_fails_feasibility_in_env():
    cfg = RewardConfig()
    short = DESIGNS["cube"].replace(length=0.03)  # cannot reach half way down the 8 cm cube
    env = make("cube", design=short, cost_ranges={})
    try:
        _, info = env.reset(seed=0)
        assert info["feasible"] is False
        _, _, _, _, info = env.step(np.zeros(5, dtype=np.float32))
        assert info["reward_terms"]["feasibility"] == -cfg.infeasibility_penalty < 0
        assert info["feasible"] is False
    finally:
        env.close()


def test_unknown_arm_is_rejected():
    with pytest.raises(ValueError, match="kuka, floating"):
        make("cube", arm="scara")


def test_human_render_needs_a_display(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.raises(RuntimeError, match="display"):
        make("cube", render_mode="human")


def test_record_gif(tmp_path):
    import imageio.v3 as iio

    from kgad.envs.media import record_gif
    from kgad.envs.scripted import ScriptedGrasp
    from kgad.kg import grasp_strategy, load_graph

    env = make("gear", arm="floating", max_episode_steps=20)
    try:
        info = record_gif(env, ScriptedGrasp.for_env(env, grasp_strategy(load_graph(), "Gear")), tmp_path / "ep.gif", seed=0)
    finally:
        env.close()
    frames = iio.imread(tmp_path / "ep.gif")
    assert frames.shape == (info["frames"], 360, 480, 3) and info["frames"] == 11
    assert frames.std() > 5


def test_render_rgb_array():
    env = make("egg", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        img = env.render()
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
        assert img.std() > 5  # not a blank frame
    finally:
        env.close()


def test_the_env_needs_its_facts_and_never_loads_the_graph(monkeypatch):
    def no_graph(*args, **kwargs):
        raise AssertionError("the env loaded the graph")

    monkeypatch.setattr(kg, "load_graph", no_graph)
    with pytest.raises(TypeError, match="facts"):
        GraspEnv(task="cube", design=DESIGNS["cube"], object_spec=SPECS["cube"])
    make("cube").close()  # with its facts it builds, and never asks the graph


def test_kg_prior_on_and_off_evaluate_the_same_design_in_the_same_env():
    """The evaluation env of an on/off ablation with the same design is the same task with the same
    reward (the graph shapes only the training reward, tests/test_yardstick.py)."""
    from kgad.pipeline.config import compose_config
    from kgad.pipeline.envs import make_env_factory
    from kgad.pipeline.resolve import resolve_cell

    envs = {}
    for prior in ("on", "off"):
        cfg = compose_config("task=cube", f"kg_prior={prior}", "design.length=0.06", "design.force=80",
                             "design.friction=0.7", "design.stroke=0.1", "sim.arm=floating")
        envs[prior] = make_env_factory(cfg, resolve_cell(cfg))()
    try:
        on, off = (envs[p].inner for p in ("on", "off"))  # the grasp attempts' control-level env
        assert on.design == off.design
        assert (on.pregrasp == off.pregrasp).all()
        assert (on.place_target == off.place_target).all()
        assert on.thresholds == off.thresholds  # the evaluation env: one yardstick
        assert on.reward_config == off.reward_config and on.episode_terms == off.episode_terms
    finally:
        for env in envs.values():
            env.close()


@pytest.mark.parametrize("arm", ["kuka", "floating"])
def test_a_scene_leaves_no_file_in_the_temporary_folder(arm, tmp_path, monkeypatch):
    """Every process that built a scene left a kgad_object_* folder behind (90 after an afternoon)."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    env = make("gear", arm=arm)
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.action_space.sample())
    env.reset(seed=1)  # the object is spawned again
    assert not list(tmp_path.iterdir())  # while it runs: nothing a SIGKILL would leave
    env.close()
    assert not list(tmp_path.iterdir())
