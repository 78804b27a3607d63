"""Learning curves of an experiment's arms, from the logged runs: ``python -m kgad.reports.curves``.

Every FINISHED cell logs its evaluation success rate and grasp reward against training attempts
(steps): the untrained policy at 0, a point every ``budget.eval_every`` on one fixed set of
``budget.curve_grasps`` attempts, and the final evaluation (the full protocol) last. Cells are
grouped into arms by the tags :mod:`kgad.reports.tables` groups rows by. Per arm, over its seeds
(mean, and the 95% confidence half-width of Student's t where there are two or more):

- untrained and final success, and the gain between them in points;
- convergence: the attempts at the first point after which the grasp reward stays within
  :data:`CONVERGED` of its final value;
- the area under the success curve, normalised by the attempts (the mean success while learning);
- the prior alone (``base/success_rate``: the strategy's own choices on the final evaluation's
  attempts), where the arm has one.

Per task with both a ``kg_prior=off`` and an ``on`` arm: the attempts at which the ``on`` arm's
mean reward first reaches the ``off`` arm's final mean reward, beside the ``off`` arm's
convergence. ``--figure PATH`` draws each task's arms, the seeds' mean success and grasp reward
with the band between their lowest and highest. ``--readme`` rewrites the README between the
markers of ``<experiment>_curves``. The last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import textwrap
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kgad.reports.readme import markers, write_between
from kgad.reports.tables import GROUP_TAGS, param, setting_text, split_params, study_runs, tag_text
from kgad.tracking.contract import RUN
from kgad.tracking.uri import DEFAULT_URI

#: A curve has converged from the first point after which its reward stays this close to its final value.
CONVERGED = 0.05
#: The curves read from each run.
SERIES: tuple[str, ...] = (RUN.success_rate, RUN.grasp_reward)


@dataclass(frozen=True)
class Curve:
    """One cell's learning curve: attempts (steps) and, at each, the evaluation success and grasp reward."""

    seed: str
    steps: tuple[int, ...]
    success: tuple[float, ...]
    reward: tuple[float, ...]
    base_success: float | None = None  #: the prior alone, on the final evaluation's attempts


def convergence_step(steps: tuple[int, ...], values: tuple[float, ...], tol: float = CONVERGED) -> int:
    """The step of the first point from which every later value lies within ``tol`` x |final| of
    the final value (the last step if only the last point does)."""
    final = values[-1]
    first = len(values) - 1
    for i in range(len(values) - 1, -1, -1):
        if abs(values[i] - final) > tol * abs(final):
            break
        first = i
    return steps[first]


def area(steps: tuple[int, ...], values: tuple[float, ...]) -> float:
    """The trapezoid area under the curve divided by its span of steps (the mean value over it)."""
    if len(steps) < 2 or steps[-1] == steps[0]:
        return float(values[-1])
    x, y = np.asarray(steps, dtype=float), np.asarray(values, dtype=float)
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)) / (x[-1] - x[0]))


def first_reaching(steps: tuple[int, ...], values: tuple[float, ...], level: float) -> int | None:
    """The first step whose value is at least ``level`` (None if none is)."""
    return next((s for s, v in zip(steps, values, strict=True) if v >= level), None)


def half_width(std: float, n: int) -> float | None:
    """The half-width of the 95% confidence interval of a mean of ``n`` values whose sample
    standard deviation is ``std`` (Student's t); None for fewer than two values."""
    from scipy import stats

    return None if n < 2 else float(stats.t.ppf(0.975, n - 1) * std / math.sqrt(n))


def mean_ci(values: list[float]) -> tuple[float, float | None]:
    """The mean and the half-width of its 95% confidence interval (Student's t; None for one value)."""
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return float(np.mean(values)), half_width(std, len(values))


@dataclass
class Arm:
    """One group of replicate cells and their curves."""

    group: dict[str, str]
    curves: list[Curve]

    @property
    def settings(self) -> dict[str, str]:
        """The parameters beyond the tags that set this arm apart (:func:`split_params`)."""
        return {k: v for k, v in self.group.items() if k not in GROUP_TAGS}

    @property
    def name(self) -> str:
        extra = "".join(f" {setting_text(k, v)}" for k, v in self.settings.items())
        return f"{self.group[RUN.task]} kg_prior={self.group[RUN.kg_prior]}{extra}"

    def stats(self) -> dict[str, tuple[float, float | None]]:
        """Each statistic's mean and 95% half-width over the seeds."""
        per_seed: dict[str, list[float]] = {"untrained": [], "final": [], "gain": [], "convergence": [], "auc": []}
        for c in self.curves:
            per_seed["untrained"].append(c.success[0] if c.steps[0] == 0 else float("nan"))
            per_seed["final"].append(c.success[-1])
            per_seed["gain"].append(c.success[-1] - per_seed["untrained"][-1])
            per_seed["convergence"].append(float(convergence_step(c.steps, c.reward)))
            per_seed["auc"].append(area(c.steps, c.success) if c.steps[0] == 0 else float("nan"))  # from 0 only
        base = [c.base_success for c in self.curves if c.base_success is not None]
        if base:
            per_seed["prior"] = base
        return {k: mean_ci(v) for k, v in per_seed.items()}

    def at_shared_steps(self, attr: str) -> tuple[list[int], np.ndarray]:
        """The steps all seeds share, and each seed's ``attr`` ("success" or "reward") there (seeds x steps)."""
        steps = sorted(set.intersection(*(set(c.steps) for c in self.curves)))
        return steps, np.array([[getattr(c, attr)[c.steps.index(s)] for s in steps] for c in self.curves])

    def mean_curve(self) -> tuple[tuple[int, ...], tuple[float, ...], tuple[float, ...]]:
        """The steps all seeds share, and the mean success and reward there."""
        steps, success = self.at_shared_steps("success")
        _, reward = self.at_shared_steps("reward")
        return tuple(steps), tuple(map(float, success.mean(axis=0))), tuple(map(float, reward.mean(axis=0)))


def arms(uri: str, experiment: str, parent: str | None = None, also: tuple[str, ...] = ()) -> list[Arm]:
    """The experiment's arms (FINISHED cells with a learning curve; of the sweep run ``parent``'s
    cells only, if given; with the ``also`` experiments' runs beside, as the tables'), sorted by
    their tags."""
    client, runs = study_runs(uri, experiment, "kgad.reports.curves", parent=parent, also=also)
    split = split_params(runs)  # as the tables split: replicates share every setting but the seed
    groups: dict[tuple[str, ...], list[Curve]] = {}
    for run in runs:
        if run.info.status != "FINISHED":
            continue
        history = {name: {m.step: m.value for m in client.get_metric_history(run.info.run_id, name)}
                   for name in SERIES}
        steps = sorted(set(history[RUN.success_rate]) & set(history[RUN.grasp_reward]))
        if len(steps) < 2:
            continue  # no learning curve (eval_every 0)
        key = (*(run.data.tags.get(t, "") for t in GROUP_TAGS), *(param(run, p) for p in split))
        groups.setdefault(key, []).append(Curve(
            seed=run.data.tags.get(RUN.seed, "?"), steps=tuple(steps),
            success=tuple(history[RUN.success_rate][s] for s in steps),
            reward=tuple(history[RUN.grasp_reward][s] for s in steps),
            base_success=run.data.metrics.get(RUN.base(RUN.success_rate)),
        ))
    return [Arm(dict(zip((*GROUP_TAGS, *split), key, strict=True)),
                sorted(groups[key], key=lambda c: (len(c.seed), c.seed))) for key in sorted(groups)]


def _cell(value: tuple[float, float | None], fmt: str, unit: str = "") -> str:
    """``mean ± half`` (no half-width for one seed); "-" where a seed lacks the value (a curve
    logged without its untrained point, before the learners called ``on_batch`` at 0 frames)."""
    mean, half = value
    if math.isnan(mean):
        return "-"
    return f"{mean:{fmt}}" + (f" ± {half:{fmt}}" if half is not None else "") + unit


def markdown(table: list[Arm]) -> str:
    """Per arm: seeds, untrained, final and prior success, the gain, convergence and the area
    (mean ± 95% half-width over seeds; no half-width for one seed); then each task's knowledge
    speed-up (the attempts at which kg_prior=on first reaches kg_prior=off's final reward)."""
    extra = list(table[0].settings) if table else []
    head = ["task", "algo", "kg_prior", "budget", *extra, "seeds", "untrained success", "final success", "gain (points)",
            "prior alone", "converged at (attempts)", "mean success while learning"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for arm in table:
        s = arm.stats()
        pct = {k: (v[0] * 100, None if v[1] is None else v[1] * 100) for k, v in s.items()
               if k in ("untrained", "final", "gain", "prior", "auc")}
        lines.append("| " + " | ".join([
            arm.group[RUN.task], arm.group[RUN.algo], arm.group[RUN.kg_prior], arm.group[RUN.budget],
            *(tag_text(arm.settings[k]) for k in extra), ",".join(c.seed for c in arm.curves), _cell(pct["untrained"], ".0f", "%"),
            _cell(pct["final"], ".1f", "%"), _cell(pct["gain"], ".0f"),
            _cell(pct["prior"], ".1f", "%") if "prior" in pct else "-",
            _cell(s["convergence"], ".0f"), _cell(pct["auc"], ".1f", "%"),
        ]) + " |")
    speedups = knowledge_speedups(table)
    if speedups:
        lines += ["", "| task | algo | budget | off's final grasp reward | on reaches it at (attempts) | off converged at "
                  "(attempts) | ratio |", "|---|---|---|---|---|---|---|"]
        for sp in speedups:
            reach = "never" if sp["on_reaches_at"] is None else f"{sp['on_reaches_at']:.0f}"
            ratio = "-" if sp["ratio"] is None else f"{sp['ratio']:.2f}"
            lines.append(f"| {sp['task']} | {sp['algo']} | {sp['budget']} | {sp['off_final_reward']:.2f} | {reach} | "
                         f"{sp['off_converged_at']:.0f} | {ratio} |")
    return "\n".join(lines)


def knowledge_speedups(table: list[Arm]) -> list[dict[str, Any]]:
    """Per task, learner and budget with both arms (``kg_prior=off``, no mechanism, and
    ``kg_prior=on``; a single mechanism's arm is neither): the off arm's final mean reward, the
    attempts at which the on arm's mean reward first reaches it, the off arm's mean convergence,
    and their ratio. Arms are paired only at the same settings beyond the tags (:attr:`Arm.settings`)."""
    by = {(a.group[RUN.task], a.group[RUN.algo], a.group[RUN.budget], a.group[RUN.kg_prior], a.group[RUN.mechanisms],
           *a.settings.values()): a for a in table}
    out = []
    for (task, algo, budget, prior, mechanisms, *settings), off in sorted(by.items()):
        on = next((a for k, a in by.items() if k[:4] == (task, algo, budget, "on") and list(k[5:]) == settings), None)
        if (prior, mechanisms) != ("off", "none") or on is None:
            continue
        _, _, off_reward = off.mean_curve()
        steps, _, on_reward = on.mean_curve()
        reach = first_reaching(steps, on_reward, off_reward[-1])
        converged = off.stats()["convergence"][0]
        out.append({"task": task, "algo": algo, "budget": budget, "off_final_reward": off_reward[-1], "on_reaches_at": reach,
                    "off_converged_at": converged,
                    "ratio": None if reach is None or converged == 0 else reach / converged})
    return out


def figure(table: list[Arm], path: Path, title: str) -> Path:
    """Each task's arms against attempts: success (top) and grasp reward (bottom), the seeds' mean
    with its 95% confidence band (Student's t; none for one seed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted({a.group[RUN.task] for a in table})
    arms_per_task = max((sum(a.group[RUN.task] == t for a in table) for t in tasks), default=1)
    # room below the plots for each column's legend (an arm's label wraps onto two or three lines)
    height = 6.0 + 0.45 * arms_per_task
    fig, axes = plt.subplots(2, max(1, len(tasks)), figsize=(4.8 * max(1, len(tasks)), height), squeeze=False)
    for col, task in enumerate(tasks):
        for arm in (a for a in table if a.group[RUN.task] == task):
            extra = "".join(f", {setting_text(k, v)}" for k, v in arm.settings.items())
            label = textwrap.fill(f"{arm.group[RUN.algo]} kg_prior={arm.group[RUN.kg_prior]} "
                                  f"({arm.group[RUN.budget]}{extra}, {len(arm.curves)} seed(s))", width=52)
            for row, attr in ((0, "success"), (1, "reward")):
                steps, ys = arm.at_shared_steps(attr)
                mean = ys.mean(axis=0)
                line, = axes[row][col].plot(steps, mean, marker="o", markersize=3, label=label)
                if len(ys) > 1:  # the seeds' 95% confidence band of the mean
                    half = np.array([half_width(float(sd), len(ys)) for sd in ys.std(axis=0, ddof=1)])
                    axes[row][col].fill_between(steps, mean - half, mean + half, color=line.get_color(), alpha=0.2)
        axes[0][col].set_title(task)
        axes[0][col].set_ylabel("evaluation success")
        axes[0][col].set_ylim(-0.05, 1.05)
        axes[1][col].set_ylabel("grasp reward")
        for row in (0, 1):
            axes[row][col].set_xlabel("training attempts")
            axes[row][col].set_xlim(left=0)
            axes[row][col].grid(alpha=0.3)
        axes[1][col].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2))  # below, off the curves
    from kgad.reports.figures import save

    return save(fig, path, title)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m kgad.reports.curves", description=__doc__.split("\n\n")[0])
    parser.add_argument("--tracking-uri", default=DEFAULT_URI)
    parser.add_argument("--experiment", default="skill_arms")
    parser.add_argument("--readme", type=Path)
    parser.add_argument("--figure", type=Path)
    parser.add_argument("--missing-ok", action="store_true",
                        help="an experiment the store lacks leaves the page and figure as they are (exit 0)")
    parser.add_argument("--also", action="append", default=[], metavar="EXPERIMENT",
                        help="add that experiment's runs at this one's tasks and budgets (repeatable), as the tables'")
    args = parser.parse_args(argv)
    try:
        table = arms(args.tracking_uri, args.experiment, also=tuple(args.also))
    except SystemExit as err:
        if not args.missing_ok:
            raise
        print(f"{err} (left as it is)", file=sys.stderr)
        print(json.dumps({"experiment": args.experiment, "missing": True}))
        return 0
    text = markdown(table)
    if args.readme:
        write_between(args.readme, *curve_markers(args.experiment), text, "kgad.reports.curves")
    if args.figure and table:
        figure(table, args.figure, f"{args.experiment}: evaluation on a fixed set of attempts while training")
    print(text)
    print(json.dumps({"arms": [{**a.group, "curves": [asdict(c) for c in a.curves]} for a in table],
                      "speedups": knowledge_speedups(table)}, allow_nan=False, default=str))
    return 0


def curve_markers(experiment: str) -> tuple[str, str]:
    """The markers (of docs/results.md) of an experiment's learning-curve statistics."""
    _, end = markers(f"{experiment}_curves")
    return (f"<!-- table:{experiment}_curves:begin (generated by python -m kgad.reports.curves --experiment "
            f"{experiment} --readme docs/results.md) -->", end)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
