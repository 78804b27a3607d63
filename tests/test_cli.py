"""Every entry point answers ``--help`` with its usage and exit 0; kgad.run's lists the groups a
user picks from, not the schemas' internal group."""

from __future__ import annotations

import subprocess
import sys

import pytest

from kgad.pipeline.config import CONF_DIR

ENTRY_POINTS = [
    "kgad.run", "kgad.replay", "kgad.tools.probe", "kgad.tools.boundaries", "kgad.tools.choices",
    "kgad.tools.bench.cell", "kgad.tools.bench.learners", "kgad.tools.bench.sweep", "kgad.kg",
    "kgad.extract", "kgad.reports.tables", "kgad.reports.curves", "kgad.reports.writeback",
    "kgad.tracking.archive", "kgad.tracking.server", "kgad.tracking",
]


@pytest.mark.parametrize("module", ENTRY_POINTS)
def test_every_entry_point_answers_help(module):
    proc = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr and f"python -m {module} " in proc.stdout, proc.stdout[:500]  # its usage


def test_the_cells_help_lists_every_config_group_and_hides_the_schemas():
    proc = subprocess.run([sys.executable, "-m", "kgad.run", "--help"], capture_output=True, text=True, timeout=120)
    groups = {line.split(":", 1)[0] for line in proc.stdout.split("== Config")[1].splitlines() if ": " in line}
    folders = {d.name for d in CONF_DIR.iterdir() if d.is_dir() and d.name != "hydra"}
    assert folders <= groups and "schema" not in groups, proc.stdout[:2000]
    assert "task: cube, egg, gear" in proc.stdout
