"""Config composition: every option composes; bad input fails at compose time, clearly."""

from __future__ import annotations

import pytest
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ValidationError

from kgad.pipeline.config import CONF_DIR, MECHANISMS, ConfigError, typed

GROUPS = ["task", "algo", "parameter", "design", "kg_prior", "budget", "tracking"]


def options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option", [(g, o) for g in GROUPS for o in options(g)])
def test_every_option_composes(compose_cfg, group, option):
    cfg = compose_cfg(f"{group}={option}")
    assert cfg[group] is not None
    if "name" in cfg[group]:
        assert str(cfg[group].name) == option


def test_defaults_are_the_documented_default_cell(compose_cfg):
    cfg = compose_cfg()
    assert (cfg.task.name, cfg.algo.name, cfg.parameter.name, cfg.kg_prior.name, cfg.budget.name) == (
        "egg", "ppo", "length", "on", "quick",
    )
    assert cfg.kg_prior.name == "on"  # the quoted "on" option, not a YAML boolean
    assert all(cfg.kg_prior[m] is True for m in MECHANISMS)  # kg_prior=on sets every mechanism
    assert cfg.algo.lr == 0.005 and cfg.algo.minibatch_size == 256
    assert cfg.tracking.uri == "sqlite:///mlflow.db"
    assert cfg.task.lift_height == 0.10 and cfg.task.move_distance == 0.10


def test_kg_prior_off_composes_as_disabled(compose_cfg):
    cfg = compose_cfg("kg_prior=off")
    assert all(cfg.kg_prior[m] is False for m in MECHANISMS)  # kg_prior=off sets none
    assert cfg.kg_prior.name == "off"


def test_paper_budget_is_40k_steps_and_10x200_eval(compose_cfg):
    cfg = compose_cfg("budget=paper")
    assert cfg.budget.total_frames >= 40_000
    assert (cfg.budget.eval_episodes, cfg.budget.eval_grasps) == (10, 200)


def test_unknown_task_fails_naming_the_allowed_options(compose_cfg):
    with pytest.raises(ConfigCompositionException) as err:
        compose_cfg("task=banana")
    text = str(err.value)
    assert "banana" in text and all(t in text for t in ("cube", "egg", "gear"))


def test_string_for_a_float_fails_naming_the_key(compose_cfg):
    with pytest.raises((ValidationError, ConfigCompositionException)) as err:
        compose_cfg("parameter.value=abc")
    text = str(err.value) + str(err.value.__cause__ or "")
    assert "abc" in text and "value" in text


def test_typo_in_a_key_fails(compose_cfg):
    with pytest.raises(ConfigCompositionException):
        compose_cfg("algo.learning_rate=0.1")


def test_experiment_files_are_global_overrides(compose_cfg):
    for name in options("experiment"):
        text = (CONF_DIR / "experiment" / f"{name}.yaml").read_text()
        assert text.startswith("# @package _global_"), name
        cfg = compose_cfg(f"experiment={name}")
        assert cfg.task.name and cfg.parameter.name
        # each experiment's runs are one MLflow experiment of its own name, never the default's
        assert cfg.tracking.experiment == name, f"conf/experiment/{name}.yaml: set tracking.experiment: {name}"


@pytest.mark.parametrize(("override", "match"), [
    ("budget.eval_every=-1", r"budget.eval_every=-1 is not allowed: it must be an integer >= 0"),
    ("budget.curve_grasps=0", r"budget.curve_grasps=0 is not allowed: it must be an integer >= 1"),
])
def test_a_bad_learning_curve_setting_is_refused_naming_the_key(compose_cfg, override, match):
    with pytest.raises(ConfigError, match=match):
        typed(compose_cfg("budget=paper", override))


def test_curve_points_fall_on_every_n_frames_before_the_end(compose_cfg, monkeypatch):
    import kgad.pipeline.cell as cell
    from kgad.algos import EvalResult, TrainResult

    calls = []
    monkeypatch.setattr(cell, "evaluate", lambda *a, **k: calls.append((k["grasps"], k["seed"])) or EvalResult(
        avg_reward=-4.0, std_reward=0.0, success_rate=0.5, lift_rate=1.0, grasps=k["grasps"]))
    hook = cell.curve_evaluator(compose_cfg("budget=paper"), lambda: None)  # type: ignore[arg-type,return-value]
    result = TrainResult(actor=None)  # type: ignore[arg-type]
    for frames in range(0, 40960 + 1, 1024):  # 0: the learners' call before training
        result.frames = frames
        hook(result)
    # 0: the untrained policy; 40960: the final evaluation's
    assert [f for f, _ in result.curves["eval/success_rate"]] == list(range(0, 40960, 4096))
    # the same 50 attempts at every point (one seed), apart from the final evaluation's
    assert calls == [(50, cell.CURVE_SEED_OFFSET)] * 10 and result.curves["eval/grasp_reward"][1] == (4096, -0.08)


def test_importing_the_config_schemas_does_not_import_the_physics_engine_or_torch():
    """kgad.pipeline.config types every config group, the env's reward and task values included, without
    pybullet or torch (a sweep's launcher, the config tests and the tables import it cheaply)."""
    import subprocess
    import sys

    code = "import sys, kgad.pipeline.config; print(sorted({'pybullet', 'torch'} & set(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_an_experiment_file_overrides_the_root_configs_own_keys(tmp_path):
    """An experiment's root keys (the seed, a generic default) take effect: the root config's own
    values come before the experiment in the defaults list, not after it (where they would
    silently win over the experiment's)."""
    import shutil

    from kgad.pipeline.config import compose_dict

    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    (conf / "experiment" / "probe.yaml").write_text(
        "# @package _global_\nseed: 7\ngeneric:\n  length: {default: 0.05}\nbudget:\n  eval_grasps: 3\n")
    cfg = compose_dict("experiment=probe", conf_dir=conf)
    assert (cfg.seed, cfg.generic.length.default, cfg.budget.eval_grasps) == (7, 0.05, 3)
    assert compose_dict("experiment=probe", "seed=3", conf_dir=conf).seed == 3
