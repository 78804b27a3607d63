"""SHACL validation, the ``python -m kgad.kg`` CLI, Turtle round trip, and experience write-back."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import rdflib
from rdflib.compare import isomorphic

from kgad.kg import KGAD, ShapeError, feasible_bounds, load_graph, recommendation, validate
from kgad.kg import experience as xp
from kgad.kg import optima as xo
from kgad.kg.cli import main
from kgad.kg.graph import DEFAULT_PATH


@pytest.fixture()
def graph_dir(tmp_path: Path) -> Path:
    """A writable copy of the shipped graph folder."""
    folder = tmp_path / "graph"
    shutil.copytree(DEFAULT_PATH, folder)
    return folder


def _edit(folder: Path, old: str, new: str) -> None:
    path = folder / "kgad.ttl"
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))


def run_cli(capsys, *argv: str, cli=main) -> tuple[int, dict | None, str]:
    code = cli(list(argv))
    out, err = capsys.readouterr()
    lines = [line for line in out.splitlines() if line.strip()]
    return code, (json.loads(lines[-1]) if lines else None), err


# --- SHACL ---------------------------------------------------------------------------------------


def test_shipped_graph_conforms():
    assert validate(load_graph()) == []


@pytest.mark.parametrize(
    ("old", "new", "focus", "path", "message"),
    [
        (
            'kgad:mass "1.5"^^xsd:double ;',
            "",
            "kgad:Cube",
            "kgad:mass",
            "an object needs exactly one kgad:mass",
        ),
        (
            'kgad:typicalMin "0.02"^^xsd:double ; kgad:typicalMax "0.15"^^xsd:double',
            'kgad:typicalMin "0.15"^^xsd:double ; kgad:typicalMax "0.02"^^xsd:double',
            "kgad:Stroke",
            "kgad:typicalMin",
            "must be below kgad:typicalMax",
        ),
        (
            'kgad:typicalMin "0.03"^^xsd:double',
            'kgad:typicalMin "-0.03"^^xsd:double',
            "kgad:Length",
            "kgad:typicalMin",
            "non-negative",
        ),
        (
            'kgad:output kgad:Stroke ; kgad:side "lower" ; kgad:formula "min_stroke" ;\n'
            '    kgad:hasInput [ a kgad:RuleInput ; kgad:argument "object_width" ; kgad:quantity kgad:sizeY ] ,\n'
            '                  [ a kgad:RuleInput ; kgad:argument "clearance" ; kgad:quantity kgad:clearancePerSide ] ;',
            'kgad:output kgad:Stroke ; kgad:side "lower" ; kgad:formula "min_stroke" ;',
            "kgad:StrokeClearance",
            "kgad:hasInput",
            "a rule needs at least one kgad:hasInput",
        ),
    ],
    ids=["removed-mass", "inverted-range", "negative-range", "rule-without-inputs"],
)
def test_shacl_catches(graph_dir, capsys, old, new, focus, path, message):
    _edit(graph_dir, old, new)
    with pytest.raises(ShapeError) as err:
        load_graph(graph_dir)
    assert any(v.focus == focus and v.path == path and message in v.message for v in err.value.violations)
    code, report, stderr = run_cli(capsys, "validate", "--graph", str(graph_dir))
    assert code == 1 and report is not None and report["conforms"] is False
    assert {"focus": focus, "path": path} in [{"focus": v["focus"], "path": v["path"]} for v in report["violations"]]
    assert f"violation: {focus} {path}" in stderr
    # every other command refuses the graph, naming the violation
    code, report, stderr = run_cli(capsys, "recommend", "task=cube", "--graph", str(graph_dir))
    assert code == 1 and report is None and focus in stderr and "SHACL" in stderr


def test_turtle_syntax_error_names_file_and_line(graph_dir, capsys):
    (graph_dir / "broken.ttl").write_text("@prefix kgad: <https://kgad.dev/ontology#> .\n\nkgad:A kgad:b \"x ;\n")
    code, report, stderr = run_cli(capsys, "validate", "--graph", str(graph_dir))
    assert code == 1 and report is None
    assert "broken.ttl" in stderr and "line 3" in stderr


def test_turtle_round_trip_is_isomorphic(tmp_path):
    graph = load_graph()
    text = graph.serialize(format="turtle")
    back = rdflib.Graph().parse(data=text, format="turtle")
    assert len(back) == len(graph) and isomorphic(back, graph)


# --- CLI -----------------------------------------------------------------------------------------


def test_bounds_command(capsys):
    code, report, _ = run_cli(capsys, "bounds", "task=cube", "parameter=force", "friction=0.5")
    assert code == 0 and report is not None
    assert set(report["given"]) == {"length", "friction", "stroke"} and report["given"]["friction"] == 0.5
    b = feasible_bounds(load_graph(), "cube", "force", report["given"])
    assert (report["lower"], report["upper"]) == (b.lower, b.upper)
    assert report["lower_constraint"] == b.lower_constraint and "kgad:ForceLaw" in report["lower_constraint"]
    assert report["upper_constraint"] == b.upper_constraint


def test_bounds_bad_input(capsys):
    code, _, err = run_cli(capsys, "bounds", "task=cube", "parameter=mass")
    assert code == 2 and "parameter='mass' is not allowed; allowed: length, force, friction, stroke" in err
    code, _, err = run_cli(capsys, "bounds", "task=pear", "parameter=force")
    assert code == 1 and "unknown task/object 'pear'; allowed: cube, egg, gear" in err
    code, _, err = run_cli(capsys, "bounds", "task=cube", "parameter=force", "friction=lots")
    assert code == 2 and "friction='lots' is not a number" in err


def test_recommend_and_query_commands(capsys):
    code, report, _ = run_cli(capsys, "recommend", "task=gear")
    assert code == 0 and report is not None
    rec = recommendation(load_graph(), "gear")
    assert report["design"] == rec.design.as_dict() and report["experience"] == {}
    assert report["sources"]["friction"].startswith("pad material")
    assert report["reward_weights"]["alignment_bonus"] == 2.0 and report["thresholds"] == {}
    code, egg, _ = run_cli(capsys, "recommend", "task=egg")
    assert egg["thresholds"]["damage_force"] == 25.0 and egg["thresholds"]["damage_pressure"] > 1e8
    assert egg["reward_weights"]["damage_penalty"] == 10.0
    for p, b in report["bounds"].items():
        assert b["lower"] <= report["design"][p] <= b["upper"]
    code, report, _ = run_cli(
        capsys, "query", "SELECT ?o ?m WHERE { ?o a kgad:GraspObject ; kgad:mass ?m } ORDER BY ?m"
    )
    assert code == 0 and report == {"vars": ["o", "m"], "rows": [["kgad:Egg", 0.054], ["kgad:Gear", 0.2], ["kgad:Cube", 1.5]], "count": 3}
    code, report, _ = run_cli(capsys, "query", "ASK { kgad:Egg kgad:hasMaterial kgad:Eggshell }")
    assert code == 0 and report == {"ask": True}
    code, _, err = run_cli(capsys, "query", "SELEKT nonsense")
    assert code == 2 and "bad SPARQL" in err


def test_cli_as_a_module_prints_json_last():
    out = subprocess.run(
        [sys.executable, "-m", "kgad.kg", "bounds", "task=egg", "parameter=force"],
        capture_output=True, text=True, check=True, timeout=120,
    )
    report = json.loads(out.stdout.strip().splitlines()[-1])
    assert report["upper"] == 25.0 and "kgad:DamageLimit" in report["upper_constraint"]


# --- write-back ----------------------------------------------------------------------------------


def _runs(values_rewards: dict[float, list[float]], parameter: str = "force", task: str = "Cube",
          algorithm: str = "ppo", frames: int = xo.MIN_FRAMES) -> list[xo.RunRecord]:
    out = []
    for value, rewards in values_rewards.items():
        for seed, reward in enumerate(rewards):
            out.append(
                xo.RunRecord(
                    run_id=f"run-{parameter}-{value}-{seed}", task=task, parameter=parameter, algorithm=algorithm,
                    kg_prior=True, budget="paper", seed=seed, value=value, reward=reward, frames=frames,
                    mechanisms="bounds,fixed,reward", graph_hash="abc",
                )
            )
    return out


#: a sound sweep: three values of the force, two seeds each; 70 N has the best mean reward
SWEEP = {60.0: [1.0, 3.0], 70.0: [4.0, 6.0], 80.0: [2.0, 2.0]}


def test_optima_pick_the_best_mean_with_its_spread():
    (best,), refused = xo.optima(_runs({60.0: [1.0, 3.0], 70.0: [4.0, 6.0], 80.0: [5.0, 4.0]}), "exp")
    assert refused == []
    assert best.optimal_value == 70.0 and best.reward_mean == 5.0 and best.reward_std == pytest.approx(1.0)
    assert best.runs == ("run-force-70.0-0", "run-force-70.0-1") and best.seeds == (0, 1)
    assert (best.values_compared, best.runs_compared) == (3, 6)


def test_write_back_round_trip_and_idempotence(graph_dir):
    before = load_graph(graph_dir)
    exps, _ = xo.optima(_runs(SWEEP), "exp")
    first = xp.write_experience(exps, graph_dir)
    assert len(first.added) == 1 and first.file == graph_dir / "experience.ttl"
    after = load_graph(graph_dir)  # parses and conforms to the shapes
    (node,) = after.subjects(rdflib.RDF.type, KGAD.DesignExperience)
    assert float(after.value(node, KGAD.optimalValue).toPython()) == 70.0
    assert after.value(node, KGAD.forTask) == KGAD.Cube and after.value(node, KGAD.forParameter) == KGAD.Force
    assert sorted(str(r) for r in after.objects(node, KGAD.mlflowRun)) == ["run-force-70.0-0", "run-force-70.0-1"]
    assert after.value(node, KGAD.kgPrior).toPython() is True and str(after.value(node, KGAD.algorithm)) == "ppo"
    assert len(after) > len(before)
    # PROV-O: generated by the sweep's activity, which used the runs the optimum was derived from
    prov = rdflib.Namespace("http://www.w3.org/ns/prov#")
    activity = after.value(node, prov.wasGeneratedBy)
    assert (activity, rdflib.RDF.type, KGAD.ExperimentSweep) in after
    runs = {rdflib.URIRef(f"urn:kgad:mlflow-run:run-force-70.0-{i}") for i in (0, 1)}
    assert set(after.objects(activity, prov.used)) == runs == set(after.objects(node, prov.wasDerivedFrom))
    assert (KGAD.recordedAt, rdflib.RDFS.subPropertyOf, prov.generatedAtTime) in after
    text = (graph_dir / "experience.ttl").read_text()
    second = xp.write_experience(xo.optima(_runs(SWEEP), "exp")[0], graph_dir)
    assert second.added == [] and len(second.unchanged) == 1
    assert (graph_dir / "experience.ttl").read_text() == text and len(load_graph(graph_dir)) == len(after)


def test_recommend_prefers_experience_and_says_so(graph_dir):
    base = recommendation(load_graph(graph_dir), "cube")
    value = round(base.design.force * 1.1, 3)  # inside the bounds
    sweep = {value: [9.0], base.design.force: [1.0], round(base.design.force * 1.05, 3): [2.0]}
    xp.write_experience(xo.optima(_runs(sweep), "exp")[0], graph_dir)
    rec = recommendation(load_graph(graph_dir), "cube")
    assert rec.design.force == pytest.approx(value)
    assert rec.sources["force"].startswith("experience kgad:Experience_Cube_force_") and "force" in rec.experience
    assert recommendation(load_graph(graph_dir), "cube", use_experience=False).design == base.design


def test_write_is_atomic_when_the_result_is_invalid(graph_dir, monkeypatch):
    exps, _ = xo.optima(_runs(SWEEP), "exp")
    original = xp._triples

    def broken(graph, exp, source):
        g = original(graph, exp, source)
        g.remove((exp.iri(), KGAD.rewardStd, None))  # the shapes require it
        return g

    monkeypatch.setattr(xp, "_triples", broken)
    with pytest.raises(ShapeError, match="rewardStd"):
        xp.write_experience(exps, graph_dir)
    assert not (graph_dir / "experience.ttl").exists()
    assert not list(graph_dir.glob(".experience.ttl.*"))  # no temporary file left behind
    assert validate(load_graph(graph_dir)) == []


def test_update_from_mlflow(graph_dir, tmp_path, capsys):
    from mlflow.tracking import MlflowClient

    from kgad.reports.writeback import main as writeback

    uri = f"sqlite:///{tmp_path}/mlflow.db"
    client = MlflowClient(tracking_uri=uri)
    exp_id = client.create_experiment("sweep")
    ids = {}
    for value, seed, reward in [(0.05, 0, 1.0), (0.05, 1, 2.0), (0.07, 0, 5.0), (0.07, 1, 3.0), (0.09, 0, 0.0)]:
        run = client.create_run(exp_id)
        tags = {"task": "egg", "parameter": "length", "algo": "ppo", "kg_prior": "on", "seed": seed,
                "value": value, "budget": "smoke"}
        for k, v in tags.items():
            client.set_tag(run.info.run_id, k, str(v))
        client.log_param(run.info.run_id, "task.object", "Egg")
        client.log_metric(run.info.run_id, "eval/avg_reward", reward)
        client.log_metric(run.info.run_id, "train/frames", 40960)
        client.set_terminated(run.info.run_id, "FINISHED")
        ids[(value, seed)] = run.info.run_id
    failed = client.create_run(exp_id)  # a crashed cell is not evidence
    client.set_terminated(failed.info.run_id, "FAILED")

    code, report, _ = run_cli(capsys, "--from-mlflow", "sweep", "--tracking-uri", uri, "--graph", str(graph_dir), cli=writeback)
    assert code == 0 and report is not None and report["runs_read"] == 5 and report["refused"] == []
    (added,) = report["added"]
    assert added["optimal_value"] == 0.07 and added["reward_mean"] == 4.0 and added["reward_std"] == 1.0
    assert sorted(added["runs"]) == sorted([ids[(0.07, 0)], ids[(0.07, 1)]])
    code, report, _ = run_cli(capsys, "--from-mlflow", "sweep", "--tracking-uri", uri, "--graph", str(graph_dir), cli=writeback)
    assert code == 0 and report["added"] == [] and len(report["unchanged"]) == 1
    code, report, _ = run_cli(capsys, "recommend", "task=egg", "--graph", str(graph_dir))
    assert report["design"]["length"] == pytest.approx(0.07) and report["sources"]["length"].startswith("experience")
    code, _, err = run_cli(capsys, "--from-mlflow", "nope", "--tracking-uri", uri, "--graph", str(graph_dir), cli=writeback)
    assert code == 1 and "no MLflow experiment 'nope'" in err and "sweep" in err

    # the same runs archived and imported under another experiment name: the same experience, not a
    # second node naming the copies' ids
    from kgad.tracking.archive import export_runs, import_runs

    other = f"sqlite:///{tmp_path}/other.db"
    import_runs(export_runs(uri, "sweep"), other, "sweep_copy")
    code, report, _ = run_cli(capsys, "--from-mlflow", "sweep_copy", "--tracking-uri", other, "--graph",
                              str(graph_dir), cli=writeback)
    assert code == 0 and report["added"] == [] and len(report["unchanged"]) == 1, report
    assert sorted(report["unchanged"][0]["runs"]) == sorted([ids[(0.07, 0)], ids[(0.07, 1)]])


def test_unsound_sweeps_are_refused_with_their_reason():
    # two values compared only
    exps, refused = xo.optima(_runs({60.0: [1.0], 70.0: [2.0]}), "exp")
    assert exps == [] and "compared 2 value(s) of force, fewer than the 3 required" in refused[0].reason
    # a run that trained 0 frames is no evidence, however high its reward
    untrained = _runs({90.0: [100.0]}, frames=0)
    (best,), refused = xo.optima(_runs(SWEEP) + untrained, "exp")
    assert best.optimal_value == 70.0 and best.frames == xo.MIN_FRAMES
    assert "1 run(s) trained 0..0 frames, fewer than the 40960 required" in refused[0].reason


def test_recommend_uses_only_experience_of_the_same_learner_and_enough_frames(graph_dir):
    base = recommendation(load_graph(graph_dir), "cube")
    f = base.design.force
    sweep = {round(f * 1.1, 3): [9.0], round(f * 1.05, 3): [2.0], round(f, 3): [1.0]}
    xp.write_experience(xo.optima(_runs(sweep, algorithm="sac", frames=50_000), "exp")[0], graph_dir)
    graph = load_graph(graph_dir)
    node = next(graph.subjects(rdflib.RDF.type, KGAD.DesignExperience))
    assert graph.value(node, KGAD.budgetFrames).toPython() == 50_000
    assert str(graph.value(node, KGAD.mechanisms)) == "bounds,fixed,reward" and str(graph.value(node, KGAD.graphHash)) == "abc"
    assert recommendation(graph, "cube", algorithm="sac", min_frames=40_960).design.force == pytest.approx(f * 1.1, rel=1e-3)
    assert recommendation(graph, "cube", algorithm="ppo").design == base.design  # another learner's optimum
    assert recommendation(graph, "cube", algorithm="sac", min_frames=100_000).design == base.design  # a longer budget


def _write_one(args):
    graph_dir, values = args
    return len(xp.write_experience(xo.optima(_runs(values), "exp")[0], graph_dir).added)


def test_two_writers_at_once_lose_nothing_and_the_file_keeps_its_mode(graph_dir):
    import multiprocessing
    import os
    import stat

    target = graph_dir / "experience.ttl"
    target.write_text("# experience\n")
    os.chmod(target, 0o640)
    sweeps = [{60.0 + i: [1.0], 70.0 + i: [3.0], 80.0 + i: [2.0]} for i in (0.0, 0.5)]
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        assert pool.map(_write_one, [(graph_dir, s) for s in sweeps]) == [1, 1]
    graph = load_graph(graph_dir)
    values = sorted(graph.value(n, KGAD.optimalValue).toPython()
                    for n in graph.subjects(rdflib.RDF.type, KGAD.DesignExperience))
    assert values == [70.0, 70.5]
    assert stat.S_IMODE(target.stat().st_mode) == 0o640
