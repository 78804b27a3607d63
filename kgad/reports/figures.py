"""Figures people would rather see than numbers; each saved as PNG (headless matplotlib)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from kgad.tracking.contract import RUN  # noqa: E402

if TYPE_CHECKING:
    from kgad.reports.tables import Row


def reward_curve(curves: dict[str, list[tuple[int, float]]], path: Path, title: str) -> Path:
    """Learning curves of a cell against frames: the episode return, the mean step reward, and the
    success rate of the episodes that ended in training beside that of the periodic evaluations."""
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.2))
    panels = (
        (axes[0], ((RUN.episode_return, "training episodes"),), "episode return"),
        (axes[1], ((RUN.step_reward, "training steps"),), "mean step reward"),
        (axes[2], ((RUN.train_success_rate, "training episodes"), (RUN.success_rate, "evaluation")), "success rate"),
    )
    for ax, series, label in panels:
        for key, name in series:
            points = curves.get(key, [])
            if points:
                xs, ys = zip(*points, strict=True)
                ax.plot(xs, ys, marker="o", markersize=3, label=name)
        if len(series) > 1:
            ax.legend(fontsize=8)
        ax.set_xlabel("frames")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    return save(fig, path, title)


def ablation_bars(table: list[Row], path: Path, title: str) -> Path:
    """An experiment's arms side by side per task: the final evaluation's success (top) and grasp
    reward (bottom), the seeds' mean with its 95% confidence interval (none for one seed); an arm
    is a row of its table (the knowledge arm, and any setting that split it)."""
    from kgad.reports.curves import half_width
    from kgad.reports.tables import setting_text

    done = [r for r in table if RUN.success_rate in r.mean]
    tasks = sorted({r.group[RUN.task] for r in done})
    widest = max((sum(r.group[RUN.task] == t for r in done) for t in tasks), default=1)  # arms in one task
    fig, axes = plt.subplots(2, max(1, len(tasks)), figsize=(max(1, len(tasks)) * max(3.5, 0.9 * widest + 1.0), 6),
                             squeeze=False)
    for col, task in enumerate(tasks):
        arms = [r for r in done if r.group[RUN.task] == task]
        labels = ["\n".join(setting_text(k, r.group[k]) for k in telling(arms)) for r in arms]
        for row, (metric, name, scale) in enumerate(((RUN.success_rate, "final success [%]", 100.0),
                                                     (RUN.grasp_reward, "final grasp reward", 1.0))):
            ax = axes[row][col]
            means = [scale * r.mean.get(metric, float("nan")) for r in arms]
            halves = [scale * (half_width(r.std.get(metric, 0.0), len(r.seeds)) or 0.0) for r in arms]
            ax.bar(range(len(arms)), means, yerr=halves, capsize=4, color=[f"C{i}" for i in range(len(arms))])
            ax.set_xticks(range(len(arms)), [f"{lab}\n({len(r.seeds)} seed(s))" for lab, r in zip(labels, arms,
                                                                                                   strict=True)],
                          fontsize=7)
            ax.set_ylabel(name)
            if metric == RUN.success_rate:
                ax.set_ylim(0, 105)  # a wide interval of few seeds is cut at the possible range
            ax.grid(axis="y", alpha=0.3)
        axes[0][col].set_title(task)
    return save(fig, path, title)


def telling(arms: list[Row]) -> list[str]:
    """The group keys that tell ``arms`` apart, in order, each one only if the keys before it do not
    already decide its value (``mechanisms`` follows ``kg_prior``); ``kg_prior`` if none varies."""
    from kgad.tracking.contract import RUN

    kept: list[str] = []
    for key in arms[0].group if arms else []:
        if key == RUN.task or len({r.group[key] for r in arms}) < 2:
            continue
        decided: dict[tuple[str, ...], set[str]] = {}
        for r in arms:
            decided.setdefault(tuple(r.group[k] for k in kept), set()).add(r.group[key])
        if not kept or any(len(values) > 1 for values in decided.values()):
            kept.append(key)
    return kept or [RUN.kg_prior]


def save(fig: Any, path: Path, title: str) -> Path:
    """Title (wrapped to the figure's width, ~9 characters an inch), lay out and write a figure as
    PNG (its folder made), then free it."""
    fig.suptitle(textwrap.fill(title, width=max(30, int(9 * fig.get_figwidth()))))
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
