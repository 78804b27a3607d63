"""What the extractors' training loops share: a progress bar, and keeping the best epoch."""

from __future__ import annotations

import copy
import sys
from collections.abc import Callable
from typing import Any

from torch import nn


class Progress:
    """A tqdm bar on stderr over a model's training steps (silent with ``quiet``)."""

    def __init__(self, desc: str, total: int, quiet: bool = False):
        from tqdm import tqdm

        self.bar = tqdm(total=total, desc=desc, file=sys.stderr, disable=quiet, leave=True, dynamic_ncols=True)

    def step(self) -> None:
        self.bar.update(1)

    def note(self, **values: Any) -> None:
        self.bar.set_postfix({k: f"{v:.3f}" if isinstance(v, float) else v for k, v in values.items()})

    def close(self) -> None:
        self.bar.close()


def best_of(net: nn.Module, epochs: int, epoch: Callable[[], float], dev_f1: Callable[[], float],
            progress: Progress) -> dict[str, Any]:
    """Run ``epochs`` epochs; after each, score the dev split and keep the weights of the best
    epoch (early stopping on dev F1, as the field does). Returns the best epoch, its score and the
    dev F1 after each epoch (``dev_curve``, kept in the manifest)."""
    best, best_epoch, state, curve = -1.0, 0, None, []
    for n in range(1, epochs + 1):
        loss = epoch()
        f1 = dev_f1()
        curve.append(round(f1, 4))
        if f1 > best:
            best, best_epoch, state = f1, n, copy.deepcopy(net.state_dict())
        progress.note(epoch=n, loss=loss, dev_f1=f1, best=best)
    if state is not None:
        net.load_state_dict(state)
    progress.close()
    return {"best_epoch": float(best_epoch), "dev_f1": best, "dev_curve": curve}
