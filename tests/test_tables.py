"""Tables are built from the logged runs: replicates grouped by their tags, means over the
FINISHED runs only, the others counted beside; the results page is rewritten between its markers."""

from __future__ import annotations

import mlflow
import pytest
from mlflow.tracking import MlflowClient

from kgad.reports.readme import markers, write_between
from kgad.reports.tables import Row, best, main, markdown, overrides, rows


def log(client: MlflowClient, exp: str, algo: str, seed: int, success: float, status: str = "FINISHED") -> None:
    run = client.create_run(exp, tags={"task": "cube", "algo": algo, "kg_prior": "on", "budget": "paper",
                                       "parameter": "force", "seed": str(seed),
                                       "mechanisms": "bounds,fixed,reward", "value": "45"})
    client.log_metric(run.info.run_id, "eval/success_rate", success)
    client.log_metric(run.info.run_id, "time/cell_s", 100.0 * seed)
    client.set_terminated(run.info.run_id, status)


@pytest.fixture
def store(tmp_path):
    uri = f"sqlite:///{tmp_path}/t.db"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("learners_cube")
    log(client, exp, "ppo", 1, 0.2)
    log(client, exp, "ppo", 2, 0.6)
    log(client, exp, "ppo", 3, 0.9, status="KILLED")  # not averaged in
    log(client, exp, "sac", 1, 0.0)
    yield uri
    mlflow.set_tracking_uri(None)


def test_rows_average_finished_replicates_and_count_the_rest(store):
    table = {r.group["algo"]: r for r in rows(store, "learners_cube")}
    assert table["ppo"].seeds == ["1", "2"]
    assert table["ppo"].mean["eval/success_rate"] == pytest.approx(0.4)
    assert table["ppo"].std["eval/success_rate"] == pytest.approx(0.2 * 2**0.5)  # the sample std of 0.2, 0.6
    assert table["ppo"].mean["time/cell_s"] == pytest.approx(150.0)
    assert table["ppo"].unfinished == {"KILLED": 1}
    assert table["sac"].mean["eval/success_rate"] == 0.0 and table["sac"].unfinished == {}
    text = markdown(list(table.values()))
    assert "| cube | ppo | on | bounds,fixed,reward | paper | force | 45 | 1,2 | 40.0% ± 28.3% |" in text
    assert "1 KILLED" in text


def test_the_readme_is_rewritten_between_the_markers_only(store, tmp_path, capsys):
    begin, end = markers("learners_cube")
    readme = tmp_path / "README.md"
    readme.write_text(f"before\n{begin}\nold table\n{end}\nafter\n")
    assert main(["--tracking-uri", store, "--readme", str(readme)]) == 0
    body = readme.read_text()
    assert body.startswith(f"before\n{begin}\n| task |") and body.endswith(f"{end}\nafter\n")
    assert "old table" not in body
    with pytest.raises(SystemExit, match="no .* markers"):
        write_between(tmp_path / "README.md", "<!-- x -->", "<!-- y -->", "t", "kgad.reports.tables")


def test_the_bar_chart_is_drawn_and_linked_from_the_tables_section_relative_to_its_page(store, tmp_path):
    begin, end = markers("learners_cube")
    page = tmp_path / "docs" / "results.md"
    page.parent.mkdir()
    page.write_text(f"{begin}\n{end}\n")
    figure = tmp_path / "experiments" / "figures" / "learners_cube.png"
    assert main(["--tracking-uri", store, "--readme", str(page), "--figure", str(figure)]) == 0
    assert figure.stat().st_size > 10_000
    assert "](../experiments/figures/learners_cube.png)" in page.read_text()


def test_a_sweeps_rows_are_its_own_cells(store):
    client = MlflowClient(tracking_uri=store)
    exp = client.get_experiment_by_name("learners_cube").experiment_id
    parent = client.create_run(exp, tags={"kgad.sweep": "true"}).info.run_id
    run = client.create_run(exp, tags={"task": "cube", "algo": "td3", "kg_prior": "on", "seed": "1",
                                       "mlflow.parentRunId": parent})
    client.log_metric(run.info.run_id, "eval/success_rate", 1.0)
    client.set_terminated(run.info.run_id, "FINISHED")
    assert [r.group["algo"] for r in rows(store, "learners_cube", parent=parent)] == ["td3"]
    assert {r.group["algo"] for r in rows(store, "learners_cube")} == {"ppo", "sac", "td3"}


def test_a_missing_store_or_experiment_is_refused_by_name(store, tmp_path):
    with pytest.raises(SystemExit, match="names no SQLite file"):
        rows(f"sqlite:///{tmp_path}/typo.db", "learners_cube")
    assert not (tmp_path / "typo.db").exists()
    with pytest.raises(SystemExit, match="no experiment 'nope'"):
        rows(store, "nope")


def test_missing_ok_leaves_the_table_of_an_absent_experiment_as_it_is(store, tmp_path):
    from kgad.reports.readme import markers
    from kgad.reports.tables import main

    begin, end = markers("nope")
    readme = tmp_path / "README.md"
    readme.write_text(f"{begin}\nkept\n{end}\n")
    assert main(["--tracking-uri", store, "--experiment", "nope", "--readme", str(readme), "--missing-ok"]) == 0
    assert "kept" in readme.read_text()
    with pytest.raises(SystemExit, match="no experiment 'nope'"):
        main(["--tracking-uri", store, "--experiment", "nope", "--readme", str(readme)])


def test_a_hyperparameter_search_gets_a_row_and_a_column_per_varied_parameter(tmp_path):
    """Cells with the same tags that differ in a logged parameter (a search over algo.lr) are not
    replicates: each value has its row, and the parameter its column; the seed never splits, and a
    parameter that follows the tags (the task's resolved design) adds no column."""
    uri = f"sqlite:///{tmp_path}/t.db"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("ppo_search")
    for task, length in (("cube", "0.05"), ("egg", "0.04")):
        for lr, seed, success in (("0.005", 1, 0.2), ("0.005", 2, 0.4), ("0.0003", 1, 0.9)):
            run = client.create_run(exp, tags={"task": task, "algo": "ppo", "seed": str(seed)})
            for name, value in (("algo.lr", lr), ("seed", str(seed)), ("design.resolved.length", length)):
                client.log_param(run.info.run_id, name, value)
            client.log_metric(run.info.run_id, "eval/success_rate", success)
            client.set_terminated(run.info.run_id, "FINISHED")
    table = rows(uri, "ppo_search")
    assert [(r.group["task"], r.group["algo.lr"], r.seeds) for r in table] == [
        ("cube", "0.0003", ["1"]), ("cube", "0.005", ["1", "2"]), ("egg", "0.0003", ["1"]), ("egg", "0.005", ["1", "2"])]
    assert table[1].mean["eval/success_rate"] == pytest.approx(0.3)
    head = markdown(table).splitlines()[0]
    assert "| algo.lr | seeds |" in head and "design.resolved.length" not in head
    mlflow.set_tracking_uri(None)


def test_best_carries_the_winning_setting_of_a_search_as_overrides(tmp_path, capsys):
    """The best row is ranked by success, then lift, then evaluation reward (a search where nothing
    succeeds is decided by lift); its varied parameters come out as Hydra overrides."""
    uri = f"sqlite:///{tmp_path}/t.db"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("ppo_search")
    cells = (("0.005", "False", 0.0, 0.1, 50.0), ("0.005", "True", 0.0, 0.4, -10.0),
             ("0.0003", "False", 0.0, 0.4, 5.0), ("0.0003", "True", 0.0, 0.0, 90.0))
    for lr, norm, success, lift, reward in cells:
        run = client.create_run(exp, tags={"task": "cube", "algo": "ppo", "kg_prior": "off", "seed": "1"})
        for name, value in (("algo.lr", lr), ("algo.obs_norm", norm), ("seed", "1")):
            client.log_param(run.info.run_id, name, value)
        for name, value in (("eval/success_rate", success), ("eval/lift_rate", lift), ("eval/avg_reward", reward)):
            client.log_metric(run.info.run_id, name, value)
        client.set_terminated(run.info.run_id, "FINISHED")
    assert main(["--tracking-uri", uri, "--experiment", "ppo_search", "--best"]) == 0
    out = capsys.readouterr()
    assert out.out == "algo.lr=0.0003 algo.obs_norm=false\n"  # lift 0.4 ties; the reward decides
    assert "best of 4 rows" in out.err
    with pytest.raises(SystemExit, match="differ in no logged parameter"):
        overrides(Row(group={"task": "cube", "algo": "ppo"}, seeds=["1"], mean={}, std={}))
    with pytest.raises(SystemExit, match="no runs to choose"):
        best([])
    mlflow.set_tracking_uri(None)


def test_every_table_that_make_reproduces_has_its_markers_in_the_results_page():
    """`make reproduce-tables` and `make archive` walk the Makefile's TABLES into its RESULTS page; a
    name without its markers there would stop the first, and a table outside TABLES is never rewritten."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    lines = (root / "Makefile").read_text().splitlines()
    (tables,) = [ln for ln in lines if ln.startswith("TABLES :=")]
    (results,) = [ln for ln in lines if ln.startswith("RESULTS :=")]
    names = tables.split(":=", 1)[1].split()
    page = results.split(":=", 1)[1].strip()
    text = (root / page).read_text()
    for name in names:
        begin, end = markers(name)
        assert begin in text and end in text, f"{page} lacks the markers of table {name!r}"
    assert sorted(re.findall(r"<!-- table:(\w+):begin \(generated by python -m kgad.reports.tables ", text)) == sorted(names)
    readme = (root / "README.md").read_text()
    assert "<!-- table:" not in readme, "the README holds no generated tables: they live in the docs pages"


def test_each_generated_section_names_the_page_that_holds_its_markers():
    """A marker says which command with which page rewrites it; that page holds it, and no other does."""
    import re
    from pathlib import Path

    from kgad.extract import report
    from kgad.tools import boundaries, choices

    root = Path(__file__).resolve().parents[1]
    pages = {p: p.read_text() for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))]}
    for begin in (report.BEGIN, boundaries.BEGIN, choices.BEGIN, markers("skill_arms")[0]):
        (named,) = re.findall(r"--(?:readme|table) (\S+)\) -->", begin)
        holders = [p.relative_to(root).as_posix() for p, text in pages.items() if begin in text]
        assert holders == [named], f"{begin!r} is in {holders}, not in {named}"


def test_what_the_learner_adds_is_the_paired_difference_to_its_base_controller(tmp_path):
    """The learner − base column is the mean over seeds of each run's own difference (both scored
    on the same attempts), not the difference of the two means' roundings; a run without a base
    controller has no such value, and per-grasp rewards print to the hundredth."""
    from kgad.reports.tables import ADDED
    from kgad.tracking.contract import RUN

    uri = f"sqlite:///{tmp_path}/t.db"
    client = MlflowClient(tracking_uri=uri)
    exp = client.create_experiment("ppo_tasks")
    for seed, (policy, base) in enumerate([(14.76, 14.75), (14.70, 14.73), (14.80, 14.74)], start=1):
        run = client.create_run(exp, tags={"task": "egg", "algo": "ppo", "seed": str(seed)})
        client.log_metric(run.info.run_id, RUN.grasp_reward, policy)
        client.log_metric(run.info.run_id, RUN.base(RUN.grasp_reward), base)
        client.set_terminated(run.info.run_id, "FINISHED")
    run = client.create_run(exp, tags={"task": "cube", "algo": "ppo", "seed": "1"})
    client.log_metric(run.info.run_id, RUN.grasp_reward, 3.0)  # kg_prior=off: no base controller
    client.set_terminated(run.info.run_id, "FINISHED")
    table = {r.group["task"]: r for r in rows(uri, "ppo_tasks")}
    assert table["egg"].mean[ADDED] == pytest.approx((0.01 - 0.03 + 0.06) / 3)
    assert table["egg"].std[ADDED] == pytest.approx(0.045092497, rel=1e-6)  # sample std of 0.01, -0.03, 0.06
    assert ADDED not in table["cube"].mean
    text = markdown([table["cube"], table["egg"]])
    assert "| 14.75 ± 0.05 |" in text and "| 0.013 ± 0.045 |" in text
    cube_line = next(line for line in text.splitlines() if line.startswith("| cube"))
    assert "| 3.00 ± 0.00 | - | - | - |" in cube_line  # grasp reward, then no base success, base reward, difference
    mlflow.set_tracking_uri(None)


def test_the_base_controllers_metric_names_follow_the_policys():
    from kgad.tracking.contract import RUN

    assert RUN.base(RUN.grasp_reward) == "base/grasp_reward"
    with pytest.raises(ValueError, match="no evaluation metric"):
        RUN.base("train/frames")


def test_also_puts_another_experiments_cells_at_the_same_task_and_budget_beside_and_counts_a_shared_cell_once(tmp_path):
    """``--also``: PPO's cells of one study stand beside another study's learners at its task and
    budget (not at other tasks or budgets); a cell in both (one config_hash) is one replicate."""
    uri = f"sqlite:///{tmp_path}/t.db"
    client = MlflowClient(tracking_uri=uri)
    learners, arms = client.create_experiment("skill_learners"), client.create_experiment("skill_arms")

    def cell(exp: str, task: str, algo: str, budget: str, seed: int, success: float) -> None:
        run = client.create_run(exp, tags={"task": task, "algo": algo, "kg_prior": "off", "budget": budget,
                                           "seed": str(seed), "config_hash": f"{task}-{algo}-{budget}-{seed}"})
        client.log_metric(run.info.run_id, "eval/success_rate", success)
        client.set_terminated(run.info.run_id, "FINISHED")

    cell(learners, "egg", "sac", "screen", 1, 0.5)
    cell(learners, "egg", "ppo", "screen", 1, 0.9)  # also run in skill_arms: the same cell
    cell(arms, "egg", "ppo", "screen", 1, 0.9)
    cell(arms, "egg", "ppo", "screen", 2, 0.7)
    cell(arms, "egg", "ppo", "paper", 1, 1.0)  # another budget
    cell(arms, "gear", "ppo", "screen", 1, 1.0)  # another task
    alone = {r.group["algo"]: r.seeds for r in rows(uri, "skill_learners")}
    assert alone == {"ppo": ["1"], "sac": ["1"]}
    beside = {(r.group["task"], r.group["algo"], r.group["budget"]): r for r in rows(uri, "skill_learners", also=("skill_arms",))}
    assert sorted(beside) == [("egg", "ppo", "screen"), ("egg", "sac", "screen")]
    ppo = beside[("egg", "ppo", "screen")]
    assert ppo.seeds == ["1", "2"] and ppo.unfinished == {"duplicate": 1}
    assert ppo.mean["eval/success_rate"] == pytest.approx(0.8)
    with pytest.raises(SystemExit, match="no experiment 'nope'"):
        rows(uri, "skill_learners", also=("nope",))
    mlflow.set_tracking_uri(None)
