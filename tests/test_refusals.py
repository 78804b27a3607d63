"""Bad input is refused before any work starts, naming the key, the bad value and what is allowed
(issue 10's table of bad inputs, one test per row)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from kgad.pipeline.config import ConfigError, typed
from kgad.pipeline.resolve import DesignError


@pytest.mark.parametrize(("override", "message"), [
    ("budget.total_frames=-128", r"budget.total_frames=-128 is not allowed: it must be an integer >= 1"),
    ("budget.total_frames=0", r"budget.total_frames=0 is not allowed"),
    ("budget.total_frames=512", r"budget.total_frames=512 is not allowed: it must be at least "
                                r"budget.frames_per_batch=1024"),
    ("budget.frames_per_batch=0", r"budget.frames_per_batch=0 is not allowed: it must be an integer >= 1"),
    ("budget.frames_per_batch=1023", r"budget.frames_per_batch=1023 is not allowed: it must be a multiple of "
                                     r"budget.train_workers=2"),
    ("budget.eval_episodes=0", r"budget.eval_episodes=0 is not allowed: it must be an integer >= 1"),
    ("budget.eval_grasps=0", r"budget.eval_grasps=0 is not allowed"),
    ("budget.train_workers=0", r"budget.train_workers=0 is not allowed"),
    ("seed=-5", r"seed=-5 is not allowed: it must be an integer in \[0, 4294967296\)"),
    ("parameter.bin=10", r"parameter.bin=10 is not allowed: it must be in \[0, 9\]"),
    ("parameter.value=nan", r"parameter.value \(design.length\)=nan is not allowed: it must be a finite number"),
    ("design.force=-3", r"design.force=-3.0 is not allowed: it must be a positive finite number"),
    ("design.friction=inf", r"design.friction=inf is not allowed"),
    ("kg_prior.residual_scale=0", r"kg_prior.residual_scale=0.0 is not allowed: it must be in \(0, 1\]"),
    ("kg_prior.graph=/no/such/graph.ttl", r"kg_prior.graph='/no/such/graph.ttl' is not allowed: it names no file"),
    ("tracking.uri=sqlite:////no/such/folder/m.db", r"the folder /no/such/folder does not exist or cannot be written"),
    ("tracking.uri=http://127.0.0.1:9", r"tracking.uri='http://127.0.0.1:9' is not allowed: no MLflow tracking "
                                        r"server answers there"),
    ("tracking.uri=mlruns", r"tracking.uri='mlruns' is not allowed: MLflow 3 refuses a plain folder"),
    ("tracking.uri=foo://bar", r"tracking.uri='foo://bar' is not allowed: MLflow has no store of scheme 'foo'"),
    # the learner's values: each failed inside torch after seconds, or trained to FINISHED on nonsense
    ("algo.lr=-1", r"algo.lr=-1.0 is not allowed: it must be in \(0, 1\]"),
    ("algo.minibatch_size=0", r"algo.minibatch_size=0 is not allowed: it must be an integer >= 1"),
    ("algo.gamma=5", r"algo.gamma=5.0 is not allowed: it must be in \(0, 1\]"),
    ("algo.hidden_sizes=[]", r"algo.hidden_sizes=\[\] is not allowed: it must list one or more layer widths"),
    ("algo.init_std=0", r"algo.init_std=0.0 is not allowed: it must be in \(0, inf\)"),
    ("budget.total_frames=41000", r"budget.total_frames=41000 is not allowed: it must be a multiple of "
                                  r"budget.frames_per_batch=1024 \(training runs whole batches: 40960 or 41984\)"),
    ("+budget.foo=1", r"budget.foo is not a key of the config .*allowed there: name, total_frames"),
    ("+algo.learning_rate=0.1", r"algo.learning_rate is not a key of the config .*allowed there: name, lr,"),
])
def test_a_config_value_that_cannot_work_is_refused_when_the_config_is_typed(compose_cfg, override, message):
    with pytest.raises(ConfigError, match=message):
        typed(compose_cfg("budget=paper", override))


@pytest.mark.parametrize("override", ["algo.tau=0", "algo.init_random_frames=40960", "algo.buffer_size=10"])
def test_an_off_policy_learner_that_could_not_learn_is_refused(typed_cfg, override):
    """SAC with fewer frames than its random warm-up finished with 0 gradient steps."""
    key = override.split("=")[0]
    with pytest.raises(ConfigError, match=rf"{key}=\d+(\.0)? is not allowed"):
        typed_cfg("algo=sac", "budget=paper", override)


def test_an_unknown_actor_bound_is_refused_naming_the_allowed(typed_cfg):
    with pytest.raises(ConfigError, match=r"algo.actor_bound='sigmoid' is not allowed: it must be one of invert, tanh"):
        typed_cfg("algo=td3", "algo.actor_bound=sigmoid")


def test_a_tracking_store_that_is_not_sqlite_is_refused(compose_cfg, tmp_path):
    corrupt = tmp_path / "m.db"
    corrupt.write_text("not a database\n")
    with pytest.raises(ConfigError, match=r"m.db is not a SQLite database"):
        typed(compose_cfg(f"tracking.uri=sqlite:///{corrupt}"))


def test_a_value_below_its_range_names_the_config_key_and_the_range(typed_cfg):
    from kgad.pipeline.resolve import resolve_cell

    with pytest.raises(DesignError, match=r"parameter.value \(design.length\): length=-1 m is below the feasible "
                                          r"range \[0.031, 0.2\] m: bounded below by geometric feasibility"):
        resolve_cell(typed_cfg("task=egg", "parameter=length", "parameter.value=-1"))


def test_a_pinned_value_above_its_range_is_blamed_not_the_parameter_it_squeezes(typed_cfg):
    """design.force=1e9 leaves no feasible finger length (the beam law); the cause is the force."""
    from kgad.pipeline.resolve import resolve_cell

    with pytest.raises(DesignError, match=r"design.force: force=1e\+09 N is above the feasible range \[54.9, 100\]"):
        resolve_cell(typed_cfg("task=cube", "design.force=1e9"))


def test_a_refused_command_line_exits_2_before_any_work_or_run(tmp_path):
    store = tmp_path / "m.db"
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "seed=-5", f"tracking.uri=sqlite:///{store}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "kgad.run: error: seed=-5 is not allowed" in proc.stderr
    assert "Traceback" not in proc.stderr and not store.exists()  # no store, so no run


def test_a_sweep_with_a_bad_cell_is_refused_before_its_first_cell_starts(tmp_path):
    store = tmp_path / "m.db"
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "-m", "seed=1,-5,2", "budget=smoke",
                           f"tracking.uri=sqlite:///{store}", f"hydra.sweep.dir={tmp_path}/multirun"],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "1 of 3 cells of the sweep are refused; none was started" in proc.stderr
    assert "seed=-5 budget=smoke" in proc.stderr and "seed=-5 is not allowed" in proc.stderr
    assert "Traceback" not in proc.stderr and not store.exists()  # no cell ran, no parent run


@pytest.mark.parametrize("sweep", [False, True], ids=["cell", "sweep"])
def test_an_unknown_option_is_refused_once_with_exit_2_naming_the_allowed_ones(tmp_path, sweep):
    """Hydra alone exits 1 on a command line that does not compose, and a sweep printed it twice."""
    store = tmp_path / "m.db"
    argv = ["-m", "task=banana,egg"] if sweep else ["task=banana"]
    proc = subprocess.run([sys.executable, "-m", "kgad.run", *argv, "budget=smoke", f"tracking.uri=sqlite:///{store}",
                           f"hydra.sweep.dir={tmp_path}/multirun"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert proc.stderr.count("Could not find 'task/banana'") == 1, proc.stderr
    assert all(t in proc.stderr for t in ("cube", "egg", "gear")) and "Config search path" not in proc.stderr
    assert "Traceback" not in proc.stderr and not store.exists()  # no cell ran, no parent run


@pytest.mark.parametrize("argv", [["experiment=nosuch"], ["-m", "experiment=nosuch,skill_arms"],
                                  ["experiment=nosuch", "--cfg", "job"]], ids=["cell", "sweep", "cfg"])
def test_a_misspelled_experiment_is_refused_listing_the_experiments(tmp_path, argv):
    """It ran the default cell (the `optional` default swallowed the unknown name)."""
    store = tmp_path / "m.db"
    proc = subprocess.run([sys.executable, "-m", "kgad.run", *argv, "budget=smoke", f"tracking.uri=sqlite:///{store}",
                           f"hydra.sweep.dir={tmp_path}/multirun"], capture_output=True, text=True, timeout=300,
                          cwd=tmp_path)
    assert proc.returncode != 0 and "Could not find 'experiment/nosuch'" in proc.stderr, proc.stderr[-2000:]
    assert "skill_arms" in proc.stderr and "mechanisms" in proc.stderr  # the experiments there are
    assert not store.exists() and "task:" not in proc.stdout  # no cell ran, no config shown


def test_cfg_job_refuses_what_the_run_would_refuse(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "algo.lr=-1", "--cfg", "job"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2 and "algo.lr=-1.0 is not allowed" in proc.stderr and "task:" not in proc.stdout


def test_a_value_of_the_wrong_type_says_why_with_exit_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "budget.total_frames=1.5"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "budget.total_frames=1.5: Value '1.5' of type 'float' could not be converted to Integer" in proc.stderr


@pytest.mark.parametrize(("argv", "message"), [
    (["bounds", "task=cube", "parameter=force", "length=NaN"],
     "length='NaN' is not allowed: it must be a finite number"),
    (["query", "SELECT ?s WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }"],
     "SERVICE http://127.0.0.1:9/sparql is not allowed"),
    (["query", "SELECT ?s FROM <http://127.0.0.1:9/g.ttl> WHERE { ?s ?p ?o }"],
     "a FROM / FROM NAMED clause is not allowed"),
])
def test_the_graph_cli_refuses_what_would_blame_the_graph_or_reach_outside_it(capsys, argv, message):
    from kgad.kg.cli import main

    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_update_from_a_store_that_does_not_exist_is_refused_and_creates_nothing(capsys, tmp_path):
    from kgad.reports.writeback import main

    typo = tmp_path / "mlfow.db"
    assert main(["--from-mlflow", "sweep", "--tracking-uri", f"sqlite:///{typo}"]) == 2
    err = capsys.readouterr().err
    assert f"--tracking-uri='sqlite:///{typo}' is not allowed: {typo} does not exist" in err
    assert not typo.exists()


def test_a_reader_refuses_an_empty_store_file_and_leaves_it_empty(tmp_path, capsys):
    """kgad.tables on a 0-byte file migrated it into a 1 MB store."""
    from kgad.reports.tables import main

    empty = tmp_path / "m.db"
    empty.touch()
    with pytest.raises(SystemExit, match=r"m.db is empty \(no store to read"):
        main(["--tracking-uri", f"sqlite:///{empty}", "--experiment", "x"])
    assert empty.stat().st_size == 0


def test_a_malformed_graph_is_refused_in_one_line_with_exit_2_and_its_run_failed(tmp_path):
    """A Turtle syntax error's message sat inside a 47-line traceback (exit 1)."""
    bad = tmp_path / "bad.ttl"
    bad.write_text("@prefix kgad: <https://example.org/kgad#> .\nkgad:a kgad:b\n")
    store = tmp_path / "m.db"
    proc = subprocess.run([sys.executable, "-m", "kgad.run", f"kg_prior.graph={bad}", "budget=smoke",
                           "sim.arm=floating", "sim.gif=false", f"tracking.uri=sqlite:///{store}"],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and "bad.ttl: line" in proc.stderr and "Turtle syntax error" in proc.stderr
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{store}")
    (run,) = client.search_runs([client.get_experiment_by_name("kgad").experiment_id])
    assert run.info.status == "FAILED" and "Turtle syntax error" in run.data.tags["error"]
