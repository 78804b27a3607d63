"""Command line of one cell: ``python -m kgad.run task=gear algo=ppo kg_prior=on`` (``-m`` for sweeps).

The composed config is typed here, once (:func:`kgad.config.typed`); returns ``eval/avg_reward``
so Hydra sweepers can optimise it.
"""

from __future__ import annotations

import hydra
from omegaconf import DictConfig

from kgad.config import CONF_DIR, register_configs, typed

register_configs()


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> float:
    from kgad.cell import run_cell

    return run_cell(typed(cfg)).eval.avg_reward


if __name__ == "__main__":
    main()
