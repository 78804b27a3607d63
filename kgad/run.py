"""Command line of one cell: ``python -m kgad.run task=gear algo=ppo kg_prior=on`` (``-m`` for sweeps).

The composed config is typed here, once (:func:`kgad.pipeline.config.typed`, which also refuses a value
that cannot work); returns ``eval/avg_reward`` so Hydra sweepers can optimise it.

Exit codes of a single cell: 0 done, 2 a bad command line (a config value refused before any work
starts, or a design value outside its feasible range or a malformed knowledge graph, whose MLflow
run ends FAILED with the message), 1 a failure of the work, 128 + N stopped by signal N (SIGTERM, SIGINT: the run ends
KILLED). In a sweep (``-m``) a refused cell fails alone and the sweep goes on to the next; a
signal stops the sweep. A cell that fails in a sweep fails alone (its run ends FAILED with the
traceback; one line on stderr) and the sweep goes on; the sweep's parent run then ends FAILED,
its description naming the failed cells, and the sweep exits 1. A sweep resumes (``resume``, default true with ``-m``): a cell that already
has a FINISHED run in its experiment is skipped.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path
from typing import NoReturn

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from kgad.pipeline import sweep as sweeps
from kgad.pipeline.config import CONF_DIR, USAGE_ERROR, ConfigError, register_configs, typed

register_configs()


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def main(cfg: DictConfig) -> float:
    sweep = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        cell_cfg = typed(cfg)  # before the heavy imports: a refusal costs no time
    except ConfigError as err:
        refuse(err, sweep)
    from kgad.design import DesignError
    from kgad.kg.graph import GraphError
    from kgad.pipeline.cell import run_cell
    from kgad.pipeline.identity import cell_identity, finished_twin
    from kgad.tracking.contract import RUN
    from kgad.tracking.store import Claimed, Interrupted, StoreGone

    hydra_cfg = HydraConfig.get()
    if sweep and sweeps.stopping(hydra_cfg.sweep.dir):
        print("kgad.run: not started: a signal is stopping the sweep", file=sys.stderr)
        return float("nan")
    cell_cfg.resume = sweep if cell_cfg.resume is None else cell_cfg.resume
    if sweep:
        cell_cfg.tracking.parent_run = sweeps.parent_of(hydra_cfg.sweep.dir)
    try:
        identity = cell_identity(cell_cfg)  # once: the graph's hash and the git commit are not free
    except GraphError as err:  # an unreadable graph: refused before any run opens
        if sweep:
            return sweeps.cell_failed(int(hydra_cfg.job.num), err)
        refuse(err, sweep)
    if cell_cfg.resume and (twin := finished_twin(cell_cfg, identity)) is not None:
        print(f"kgad.run: skipped: run {twin.info.run_id} of experiment '{cell_cfg.tracking.experiment}' already "
              f"FINISHED this cell (same config_hash; resume=false redoes it)", file=sys.stderr)
        if sweep:
            sweeps.count_skipped(hydra_cfg.sweep.dir, cell_cfg.tracking.uri, int(hydra_cfg.job.num))
        return float(twin.data.metrics.get(RUN.objective, float("nan")))
    try:
        return run_cell(cell_cfg, identity, startup_s=None if sweep else process_age()).eval.avg_reward
    except (DesignError, GraphError) as err:  # a design out of range, a malformed graph: the run ended FAILED
        if sweep:
            return sweeps.cell_failed(int(hydra_cfg.job.num), err)
        refuse(err, sweep)
    except Interrupted as err:
        print(f"kgad.run: {err}: the cell's run ends KILLED with what it logged", file=sys.stderr)
        if sweep and sweeps.in_worker():
            return float("nan")  # a launcher's worker: the sweep's main process is stopping the sweep
        if sweep:
            sweeps.end_parent(hydra_cfg.sweep.dir, cell_cfg.tracking.uri, "KILLED")
        sys.exit(128 + signal.Signals[err.signal].value)
    except Claimed as err:  # another sweep of the same grid runs this cell: it counts as done here
        print(f"kgad.run: skipped: {err}", file=sys.stderr)
        if sweep:
            sweeps.count_skipped(hydra_cfg.sweep.dir, cell_cfg.tracking.uri, int(hydra_cfg.job.num))
        return float("nan")
    except StoreGone as err:
        if sweep:
            return sweeps.cell_failed(int(hydra_cfg.job.num), err)
        print(f"kgad.run: error: {err}", file=sys.stderr)
        sys.exit(1)
    except Exception as err:  # a failed cell is data: its run ended FAILED with the traceback; the sweep goes on
        if not sweep:
            raise
        return sweeps.cell_failed(int(hydra_cfg.job.num), err)


def process_age() -> float | None:
    """Seconds since this process started (Linux's /proc: interpreter, imports, config), None
    where that is not known: a single cell's start-up before its run opens."""
    try:
        fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()  # from field 3 (state) on
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        return max(0.0, uptime - int(fields[19]) / os.sysconf("SC_CLK_TCK"))  # field 22: start time in ticks
    except (OSError, ValueError, IndexError):
        return None


def refuse(err: Exception, sweep: bool) -> NoReturn:
    """A refused cell: in a sweep, fail this cell alone (the sweep goes on); else print the
    message and exit with :data:`USAGE_ERROR`."""
    if sweep:
        raise err
    print(f"kgad.run: error: {err}", file=sys.stderr)
    sys.exit(USAGE_ERROR)


def check_command_line(argv: list[str]) -> None:
    """A single cell's command line that does not compose (an unknown option, a typo in a key) is
    refused like a bad value: its message once, exit :data:`USAGE_ERROR` (Hydra alone exits 1). A
    sweep's cells are checked by its parent (kgad.pipeline.sweep.refuse_bad_cells); Hydra's own
    flags (``--help``, ``--cfg``, ...) pass through."""
    stripped = _without_cfg_flag(argv)  # `--cfg job` shows only a config the run would accept
    shown, argv = stripped != argv, stripped
    if any(a.startswith("-") for a in argv):
        return
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from kgad.pipeline.config import compose_dict, composition_error

    try:  # a sweep without -m (an experiment file sets hydra.mode: MULTIRUN): its parent checks its cells
        if any(o.is_sweep_override() for o in OverridesParser.create().parse_overrides(argv)):
            return
    except HydraException:
        pass  # not even an override: composing below names the problem

    try:
        composed = compose_dict(*argv, return_hydra_config=True)
    except (HydraException, OmegaConfBaseException) as err:
        print(f"kgad.run: error: {composition_error(err)}", file=sys.stderr)
        sys.exit(USAGE_ERROR)
    if shown:
        from omegaconf import open_dict

        with open_dict(composed):
            del composed["hydra"]
        try:
            typed(composed)
        except ConfigError as err:
            refuse(err, sweep=False)


def _without_cfg_flag(argv: list[str]) -> list[str]:
    """``argv`` without Hydra's ``--cfg``/``-c`` and its value (job, hydra, all), and ``--resolve``."""
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
        elif arg in ("--cfg", "-c"):
            skip = True
        elif arg != "--resolve" and not arg.startswith("--cfg="):
            out.append(arg)
    return out


if __name__ == "__main__":
    from kgad.tracking.uri import bound_http_retries

    bound_http_retries()  # a dead tracking server fails a cell in seconds, not MLflow's ~12 minutes
    check_command_line(sys.argv[1:])
    try:
        main()
    finally:  # a sweep whose launcher died (a killed worker) still ends its runs
        sweeps.abandoned()
