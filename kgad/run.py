"""Command line of one cell: ``python -m kgad.run task=gear algo=ppo kg_prior=on`` (``-m`` for sweeps).

The composed config is typed here, once (:func:`kgad.config.typed`, which also refuses a value
that cannot work); returns ``eval/avg_reward`` so Hydra sweepers can optimise it.

Exit codes of a single cell: 0 done, 2 a bad command line (a config value refused before any work
starts, or a design value outside its feasible range, whose MLflow run ends FAILED with the
message), 1 a failure of the work. In a sweep (``-m``) a refused cell fails alone and the sweep
goes on to the next.
"""

from __future__ import annotations

import sys
from typing import NoReturn

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from kgad.config import CONF_DIR, ConfigError, register_configs, typed

register_configs()

#: The exit code of a refused command line (argparse's).
USAGE_ERROR = 2


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> float:
    try:
        cell_cfg = typed(cfg)  # before the heavy imports: a refusal costs no time
    except ConfigError as err:
        refuse(err)
    from kgad.cell import run_cell
    from kgad.resolve import DesignError

    try:
        return run_cell(cell_cfg).eval.avg_reward
    except DesignError as err:
        refuse(err)


def refuse(err: Exception) -> NoReturn:
    """A refused cell: in a sweep, fail this cell alone (the sweep goes on); else print the
    message and exit with :data:`USAGE_ERROR`."""
    if HydraConfig.get().mode == RunMode.MULTIRUN:
        raise err
    print(f"kgad.run: error: {err}", file=sys.stderr)
    sys.exit(USAGE_ERROR)


if __name__ == "__main__":
    main()
