"""The probe: a scripted grasp of any design; the friction law F* ~ m g / mu; determinism; JSON CLI."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from kgad import kg
from kgad.mechanics import G
from kgad.tools.probe import probe


def lifts(task: str, force: float, friction: float, *extra: str) -> bool:
    report = probe([f"task={task}", f"design.force={force}", f"design.friction={friction}", "seed=0", *extra])
    return bool(report["lifted"])


def smallest_lifting_force(task: str, friction: float, iterations: int = 6) -> float:
    """Geometric bisection between 0.3x and 3x m g / mu."""
    mass = kg.object_spec(kg.load_graph(), task).mass
    nominal = mass * G / friction
    lo, hi = 0.3 * nominal, 3.0 * nominal
    assert not lifts(task, lo, friction), f"{task} lifted at 0.3 m g / mu"
    assert lifts(task, hi, friction), f"{task} not lifted at 3 m g / mu"
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        if lifts(task, mid, friction):
            hi = mid
        else:
            lo = mid
    return math.sqrt(lo * hi)


@pytest.mark.slow
@pytest.mark.parametrize("task", ["cube", "gear"])
@pytest.mark.parametrize("friction", [0.3, 0.6, 1.0])
def test_friction_law_smallest_lifting_force_is_m_g_over_mu(task, friction):
    mass = kg.object_spec(kg.load_graph(), task).mass
    found = smallest_lifting_force(task, friction)
    assert found == pytest.approx(mass * G / friction, rel=0.20)


def test_probe_is_deterministic_under_a_seed():
    args = ["task=cube", "design.force=60", "design.friction=0.5", "seed=3"]
    first, second = probe(args), probe(args)
    assert first == second
    other = probe(["task=cube", "design.force=60", "design.friction=0.5", "seed=4"])
    assert other["reward"] != first["reward"]


def test_probe_reports_a_strong_grasp_as_a_success_and_an_infeasible_design_as_such():
    strong = probe(["task=cube", "design.force=80", "design.friction=0.8", "seed=1"])
    assert strong["lifted"] and strong["moved"] and strong["placed"] and strong["success"]
    weak = probe(["task=cube", "design.force=10", "design.friction=0.5", "seed=1"])
    assert weak["feasible"] is False and any("force law" in v for v in weak["violations"])
    assert weak["lifted"] is False and weak["success"] is False


def test_cli_prints_one_json_object_as_the_last_stdout_line():
    proc = subprocess.run(
        [sys.executable, "-m", "kgad.tools.probe", "task=cube", "design.force=30", "design.friction=0.5", "seed=3"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.strip().splitlines()
    assert len(lines) == 1, proc.stdout  # logs (and pybullet's banner) go to stderr
    report = json.loads(lines[-1])
    for key in ("lifted", "moved", "placed", "success", "slip", "peak_force", "damage"):
        assert key in report, key
    for key in ("lifted", "moved", "placed", "success", "damage"):
        assert isinstance(report[key], bool), key
    assert report["design"]["force"] == 30.0 and report["sources"]["force"] == "override"


def test_cli_refuses_a_bad_value_with_a_clear_message():
    proc = subprocess.run(
        [sys.executable, "-m", "kgad.tools.probe", "design.force=abc"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert "abc" in proc.stderr and "force" in proc.stderr and proc.stdout == ""
