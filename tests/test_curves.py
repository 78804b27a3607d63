"""Learning-curve statistics from logged runs: convergence, area, confidence, and the knowledge
speed-up, on curves with answers known by hand, read back from a real MLflow store."""

from __future__ import annotations

import pytest

from kgad.reports import curves, tables
from kgad.tracking import store
from kgad.tracking.contract import RUN


def test_convergence_is_the_first_point_after_which_the_reward_stays_within_5_percent():
    steps = (0, 1000, 2000, 3000, 4000, 5000)
    # final 14.0: within 5% is [13.3, 14.7]; 13.5 at 2000 is in, but 12.0 at 3000 is not
    assert curves.convergence_step(steps, (-5.0, 10.0, 13.5, 12.0, 14.2, 14.0)) == 4000
    assert curves.convergence_step(steps, (-5.0, 10.0, 13.5, 13.4, 14.2, 14.0)) == 2000
    assert curves.convergence_step(steps, (14.0,) * 6) == 0  # flat from the start
    assert curves.convergence_step(steps, (0.0, 0.0, 0.0, 0.0, 0.0, 14.0)) == 5000


def test_area_is_the_mean_value_over_the_span_and_the_ci_is_students_t():
    assert curves.area((0, 1, 3), (0.0, 1.0, 1.0)) == pytest.approx((0.5 + 2.0) / 3)
    mean, half = curves.mean_ci([1.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(12.7062, abs=1e-3)  # t(0.975, 1 dof) x s/sqrt(2), s = sqrt(2)
    assert curves.mean_ci([0.5]) == (0.5, None)  # one seed: no interval


def _log(uri: str, prior: str, seed: int, points: list[tuple[int, float, float]], base: float | None = None,
         params: dict[str, str] | None = None, algo: str = "ppo") -> None:
    with store.cell_run(uri, "arms", f"gear-{algo}-{prior}-s{seed}") as run:
        run.log_params({"seed": str(seed), **(params or {})})
        run.set_tags({RUN.task: "gear", RUN.algo: algo, RUN.kg_prior: prior, RUN.budget: "screen",
                      RUN.seed: seed, RUN.mechanisms: "none" if prior == "off" else "bounds"})
        run.log_series([(RUN.success_rate, s, step) for step, s, _ in points]
                       + [(RUN.grasp_reward, r, step) for step, _, r in points])
        if base is not None:
            run.log_metrics({RUN.base(RUN.success_rate): base}, step=points[-1][0])


def test_arms_are_read_from_the_store_and_the_on_arm_reaches_the_off_arms_final_reward(tmp_path):
    uri = f"sqlite:///{tmp_path}/c.db"
    for seed, late in ((1, 13.0), (2, 15.0)):  # off: 0% untrained, converges at 4000 (mean 14.0 from there)
        _log(uri, "off", seed, [(0, 0.0, -20.0), (2000, 0.5, 5.0), (4000, 1.0, late), (6000, 1.0, late)])
    for seed in (1, 2):  # on: the prior already succeeds; its mean reward 14.0 first at 2000
        _log(uri, "on", seed, [(0, 1.0, 12.0), (2000, 1.0, 14.0), (4000, 1.0, 14.5), (6000, 1.0, 14.5)], base=1.0)
    table = curves.arms(uri, "arms")
    assert [a.group[RUN.kg_prior] for a in table] == ["off", "on"]
    off = table[0].stats()
    assert off["untrained"] == (0.0, 0.0) and off["final"][0] == 1.0 and off["gain"][0] == 1.0
    assert off["convergence"][0] == 4000.0
    assert off["auc"][0] == pytest.approx((0.25 + 0.75 + 1.0) * 2000 / 6000)
    assert "prior" not in off and table[1].stats()["prior"] == (1.0, 0.0)
    (speedup,) = curves.knowledge_speedups(table)
    assert speedup["off_final_reward"] == 14.0 and speedup["on_reaches_at"] == 2000 and speedup["ratio"] == 0.5
    text = curves.markdown(table)
    assert "| gear | ppo | off | screen | 1,2 | 0 ± 0% | 100.0 ± 0.0% |" in text and "| gear | ppo | screen | 14.00 | 2000 |" in text
    png = curves.figure(table, tmp_path / "fig" / "curves.png", "test")
    assert png.stat().st_size > 10_000


def test_a_missing_store_is_refused_naming_it(tmp_path):
    with pytest.raises(SystemExit, match="names no SQLite file"):
        curves.arms(f"sqlite:///{tmp_path}/none.db", "arms")
    assert not (tmp_path / "none.db").exists()


def test_the_results_page_has_the_markers_make_reproduce_tables_writes_the_curves_between():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    recipe = (root / "Makefile").read_text()
    (listed,) = [ln for ln in recipe.splitlines() if ln.startswith("CURVES :=")]
    names = listed.split(":=", 1)[1].split()
    assert "kgad.reports.curves" in recipe and "$(foreach e,$(CURVES)," in recipe and "skill_arms" in names
    page = (root / "docs" / "results.md").read_text()
    assert "--readme $(RESULTS)" in recipe and "RESULTS := docs/results.md" in recipe
    for name in names:
        begin, end = curves.curve_markers(name)
        assert begin in page and end in page and page.index(begin) < page.index(end), name


def test_a_run_from_before_a_setting_existed_is_a_seed_of_its_default_arm_not_an_arm_of_its_own(tmp_path):
    """algo.anneal_lr was added after skill_arms' first seeds were archived: those runs lack it,
    and counted as a third arm beside the new runs at its default (False) and off it (True)."""
    uri = f"sqlite:///{tmp_path}/c.db"
    _log(uri, "off", 1, [(0, 0.0, -5.0), (2000, 1.0, 6.0)])  # an older run: no algo.anneal_lr
    _log(uri, "off", 2, [(0, 0.0, -5.0), (2000, 1.0, 6.0)], params={"algo.anneal_lr": "False"})
    _log(uri, "off", 3, [(0, 0.0, -5.0), (2000, 0.5, 3.0)], params={"algo.anneal_lr": "True"})
    table = curves.arms(uri, "arms")
    assert [(a.settings, sorted(c.seed for c in a.curves)) for a in table] == [
        ({"algo.anneal_lr": "False"}, ["1", "2"]), ({"algo.anneal_lr": "True"}, ["3"])]
    assert [(r.group["algo.anneal_lr"], r.seeds) for r in tables.rows(uri, "arms")] == [
        ("False", ["1", "2"]), ("True", ["3"])]


def test_cells_that_differ_in_a_setting_beyond_the_tags_are_separate_arms_not_seeds(tmp_path):
    """As the tables split their rows: two learner settings of one task and prior are two arms,
    each in its own row and legend, and the speed-up pairs only arms of the same setting."""
    uri = f"sqlite:///{tmp_path}/c.db"
    for norm, final in (("True", 0.0), ("False", 1.0)):
        _log(uri, "off", 1, [(0, 0.0, -5.0), (2000, 1.0, 6.0), (4000, final, 6.0 * final)],
             params={"algo.normalize_advantage": norm})
    _log(uri, "on", 1, [(0, 1.0, 6.0), (2000, 1.0, 6.0), (4000, 1.0, 6.0)], params={"algo.normalize_advantage": "False"})
    table = curves.arms(uri, "arms")
    assert [(a.group[RUN.kg_prior], a.settings) for a in table] == [
        ("off", {"algo.normalize_advantage": "False"}), ("off", {"algo.normalize_advantage": "True"}),
        ("on", {"algo.normalize_advantage": "False"})]
    assert [a.stats()["final"][0] for a in table[:2]] == [1.0, 0.0]  # not averaged into 50%
    (speedup,) = curves.knowledge_speedups(table)  # the on arm pairs with the off arm of its setting
    assert speedup["off_final_reward"] == 6.0 and speedup["on_reaches_at"] == 0
    assert "| task | algo | kg_prior | budget | algo.normalize_advantage | seeds |" in curves.markdown(table)


def test_the_knowledge_speed_up_pairs_each_learners_on_arm_with_its_own_off_arm(tmp_path):
    """Several learners in one study (experiment=skill_learners): SAC's on arm is measured against
    SAC's off arm, not PPO's, and each learner has its own rows."""
    uri = f"sqlite:///{tmp_path}/c.db"
    _log(uri, "off", 1, [(0, 0.0, -5.0), (2000, 1.0, 14.0), (4000, 1.0, 14.0)], algo="ppo")
    _log(uri, "off", 1, [(0, 0.0, -5.0), (2000, 0.5, 5.0), (4000, 0.5, 6.0)], algo="sac")
    _log(uri, "on", 1, [(0, 1.0, 10.0), (2000, 1.0, 12.0), (4000, 1.0, 14.5)], algo="ppo")
    _log(uri, "on", 1, [(0, 1.0, 10.0), (2000, 1.0, 12.0), (4000, 1.0, 14.5)], algo="sac")
    table = curves.arms(uri, "arms")
    assert [(a.group[RUN.algo], a.group[RUN.kg_prior]) for a in table] == [
        ("ppo", "off"), ("ppo", "on"), ("sac", "off"), ("sac", "on")]
    speedups = {sp["algo"]: (sp["off_final_reward"], sp["on_reaches_at"]) for sp in curves.knowledge_speedups(table)}
    assert speedups == {"ppo": (14.0, 4000), "sac": (6.0, 0)}


def test_a_curve_without_its_untrained_point_reports_no_gain_or_area():
    """Runs logged before the learners evaluated at 0 frames start at the first eval_every: their
    untrained success, gain and area are unknown ("-"), not taken from the first trained point."""
    arm = curves.Arm({t: "" for t in curves.GROUP_TAGS} | {RUN.task: "gear", RUN.kg_prior: "off", RUN.budget: "screen"},
                     [curves.Curve("1", (2048, 4096), (1.0, 1.0), (14.2, 14.4))])
    row = curves.markdown([arm]).splitlines()[2]
    assert row == "| gear |  | off | screen | 1 | - | 100.0% | - | - | 2048 | - |"
