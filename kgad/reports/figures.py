"""Figures people would rather see than numbers; each saved as PNG (headless matplotlib)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from kgad.tracking.contract import RUN  # noqa: E402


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
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
