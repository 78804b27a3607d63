"""``make bench-sweep``: a sweep's cells per hour under each launcher, as ratios within one run.

The same smoke sweep (``--cells`` seeds of the default cell, ``budget=smoke``) is run under
Hydra's basic launcher (one cell after another, in the sweep's process) and under each other
launcher given (joblib with ``--jobs`` workers by default), each into its own fresh SQLite store,
in rounds that alternate the launchers so a change in the machine's load falls on all of them.
A sweep's wall time counts from the command's start to its end (interpreter, Ray's start, ...):
what a user waits for. Every cell must end FINISHED, or the number is refused.

The last stdout line is JSON. Usage: ``python -m kgad.tools.bench.sweep [--cells 4] [--jobs 2] [--rounds 1]
[--launchers joblib ray_local]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mlflow.tracking import MlflowClient

from kgad.tracking.contract import RUN

#: Each launcher's overrides (``{jobs}``: the workers).
LAUNCHERS = {
    "basic": ["hydra/launcher=basic"],  # the cells one by one in the sweep's process (the default is joblib)
    "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs={jobs}"],
    "ray_local": ["hydra/launcher=ray_local", "hydra.launcher.ray.init.num_cpus={jobs}",
                  "hydra.launcher.ray.remote.num_cpus=1"],
    "submitit_local": ["hydra/launcher=submitit_local"],
}


def run_sweep(launcher: str, cells: int, jobs: int, folder: Path) -> float:
    """Wall seconds of one smoke sweep of ``cells`` cells under ``launcher``; all must FINISH."""
    store = f"sqlite:///{folder}/mlflow.db"
    args = [sys.executable, "-m", "kgad.run", "-m", f"seed={','.join(str(s) for s in range(1, cells + 1))}",
            "budget=smoke", "sim.gif=false", "quiet=true", f"tracking.uri={store}", "tracking.experiment=bench",
            f"hydra.sweep.dir={folder}/multirun", *[o.format(jobs=jobs) for o in LAUNCHERS[launcher]]]
    tic = time.perf_counter()
    done = subprocess.run(args, cwd=folder, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - tic
    if done.returncode:
        raise RuntimeError(f"the {launcher} sweep failed ({done.returncode}): {done.stderr[-2000:]}")
    client = MlflowClient(store)
    exp = client.get_experiment_by_name("bench")
    if exp is None:
        raise RuntimeError(f"the {launcher} sweep recorded no experiment in {store}")
    runs = [r for r in client.search_runs([exp.experiment_id]) if RUN.sweep not in r.data.tags]
    finished = sum(r.info.status == "FINISHED" for r in runs)
    if finished != cells:
        raise RuntimeError(f"the {launcher} sweep finished {finished} of {cells} cells")
    return wall


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(prog="python -m kgad.tools.bench.sweep", description=__doc__.split("\n\n")[0])
    parser.add_argument("--cells", type=int, default=4, help="cells per sweep (seeds 1..N; default 4)")
    parser.add_argument("--jobs", type=int, default=2, help="workers of the parallel launchers (default 2)")
    parser.add_argument("--rounds", type=int, default=1, help="rounds of all launchers, alternating (default 1)")
    parser.add_argument("--launchers", nargs="+", default=["joblib"], choices=sorted(set(LAUNCHERS) - {"basic"}),
                        help="the launchers compared with basic (default: joblib)")
    args = parser.parse_args(argv)
    names = ["basic", *args.launchers]
    walls: dict[str, list[float]] = {name: [] for name in names}
    for rnd in range(args.rounds):
        for name in names if rnd % 2 == 0 else names[::-1]:
            with tempfile.TemporaryDirectory(prefix=f"kgad-bench-{name}-") as folder:
                wall = run_sweep(name, args.cells, args.jobs, Path(folder))
            walls[name].append(wall)
            print(f"round {rnd + 1}: {name:>14}: {args.cells} cells in {wall:6.1f} s = "
                  f"{3600 * args.cells / wall:6.1f} cells/hour", file=sys.stderr, flush=True)
    base = statistics.median(walls["basic"])
    result = {"cells": args.cells, "jobs": args.jobs, "rounds": args.rounds,
              "wall_s": {k: statistics.median(v) for k, v in walls.items()},
              "cells_per_hour": {k: 3600 * args.cells / statistics.median(v) for k, v in walls.items()},
              "speedup_vs_basic": {k: base / statistics.median(v) for k, v in walls.items()}}
    for name in args.launchers:
        print(f"{name}: {result['speedup_vs_basic'][name]:.2f}x the cells per hour of the basic launcher "
              f"(one cell at a time)", file=sys.stderr)
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
