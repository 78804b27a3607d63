"""``make bench``: where a cell's time goes, measured as ratios within one run.

Two parts, both on this machine at this moment:

1. **Cell against physics** (skip with ``--env-only``): a ``quick`` cell's wall time, and the time of
   the same number of bare ``stepSimulation`` calls on the same scene; their ratio.
2. **env.step against its own physics**, for each arm (``kuka``, ``floating``): scripted grasp
   episodes (so the fingers really squeeze, lift and carry the object) with every
   ``stepSimulation`` call inside ``env.step`` timed. The overhead is what ``env.step`` costs on
   top of those calls: IK, target interpolation, observation, contacts, reward. Measuring inside
   the step keeps the scene identical; a separate bare run after a reset would time a resting
   object without contacts and understate the physics. Also the floating arm's speed-up.
3. **Grasp attempts** (``env=skill``), for each task and arm: attempts per second at the grasp
   strategy's own choices, the physics seconds per attempt and the env's overhead over them
   (the planned sequence, observations, contacts, reward). Skip with ``--no-attempts``.

The last stdout line is JSON. Usage: ``python -m kgad.tools.bench.cell [--env-only] [--no-attempts] [hydra overrides]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import tempfile
import time
from typing import Any

from kgad.envs.scripted import ScriptedGrasp
from kgad.facts import GraspStrategy
from kgad.pipeline.cell import run_cell
from kgad.pipeline.config import Config, compose_config
from kgad.pipeline.envs import grasp_env_factory, grasp_strategy_of
from kgad.pipeline.resolve import resolve_cell

#: env.step calls timed per arm in part 2.
ENV_STEPS = 3000
#: Grasp attempts timed per task and arm in part 3.
ATTEMPTS = 20


def time_raw_substeps(make_env, substeps: int, seed: int = 0) -> float:
    """Wall seconds of ``substeps`` bare stepSimulation calls on the cell's scene, after a reset."""
    env = make_env()
    env.reset(seed=seed)
    sim = env.unwrapped.sim
    tic = time.perf_counter()
    sim.step(substeps)
    wall = time.perf_counter() - tic
    env.close()
    return wall


def time_env_step(make_env, strategy: GraspStrategy, steps: int = ENV_STEPS, seed: int = 0) -> dict[str, float]:
    """Scripted-grasp ``env.step`` calls, against the stepSimulation calls inside them
    (``Sim.physics_time`` accumulates exactly those)."""
    env = make_env()
    base = env.unwrapped
    policy = ScriptedGrasp.for_env(env, strategy)
    obs, _ = env.reset(seed=seed)
    policy.reset()
    clock = time.perf_counter
    wall = 0.0
    physics = 0.0
    episodes = 0
    for _ in range(steps):
        action = policy(obs)
        p0 = base.physics_time
        t = clock()
        obs, _, terminated, truncated, _ = env.step(action)
        wall += clock() - t
        physics += base.physics_time - p0
        if terminated or truncated:
            episodes += 1
            obs, _ = env.reset()
            policy = ScriptedGrasp.for_env(env, strategy)
    env.close()
    return {
        "env_step_ms": 1000 * wall / steps,
        "physics_ms": 1000 * physics / steps,
        "overhead": wall / physics - 1.0,
        "episodes": float(episodes),
    }


def time_attempts(cfg: Config, attempts: int = ATTEMPTS, random: bool = False) -> dict[str, float]:
    """Grasp attempts of the skill env at the strategy's own choices (``kg_prior=on``: the prior,
    action 0) or, ``random``, at uniform random actions (what an untrained learner tries; many
    fail), against the stepSimulation calls inside them."""
    import numpy as np

    from kgad.pipeline.envs import make_env_factory

    env = make_env_factory(cfg, resolve_cell(cfg))()
    wall = physics = 0.0
    steps = successes = 0
    rng = np.random.default_rng(0)
    for seed in range(attempts):
        env.reset(seed=seed)
        shape = tuple(env.action_space.shape or ())
        action = rng.uniform(-1.0, 1.0, shape) if random else np.zeros(shape)
        p0, t = env.unwrapped.physics_time, time.perf_counter()  # type: ignore[attr-defined]
        _, _, _, _, info = env.step(action.astype(np.float32))
        wall += time.perf_counter() - t
        physics += env.unwrapped.physics_time - p0  # type: ignore[attr-defined]
        steps += int(info["steps"])
        successes += int(info["success"])
    env.close()
    return {"attempts_per_s": attempts / wall, "physics_s_per_attempt": physics / attempts,
            "overhead": wall / physics - 1.0, "steps_per_attempt": steps / attempts,
            "success_rate": successes / attempts}


def _compose(argv: list[str], tmp: str) -> Config:
    return compose_config("budget=quick", f"tracking.uri=sqlite:///{tmp}/bench.db", "tracking.experiment=bench", *argv)


def parse(argv: list[str]) -> tuple[argparse.Namespace, list[str]]:
    """The flags, and the Hydra overrides (every other argument) of the cells it times."""
    parser = argparse.ArgumentParser(prog="python -m kgad.tools.bench.cell",
                                     description="Where a cell's time goes, measured as ratios within one run.",
                                     epilog="Other arguments are Hydra overrides of the timed cells, e.g. task=gear.")
    parser.add_argument("--env-only", action="store_true", help="skip part 1 (a quick cell against its physics)")
    parser.add_argument("--no-attempts", action="store_true", help="skip part 3 (grasp attempts per task and arm)")
    return parser.parse_known_args(argv)


def main(argv: list[str]) -> dict[str, Any]:
    flags, argv = parse(argv)
    env_only, no_attempts = flags.env_only, flags.no_attempts
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="kgad-bench-") as tmp:
        cfg = _compose(argv, tmp)
        task = cfg.task.name
        if not env_only:
            out = run_cell(cfg)
            make_env = grasp_env_factory(cfg, out.resolution)
            probe = make_env()
            substeps = int(probe.unwrapped.sim.substeps)  # type: ignore[attr-defined]
            probe.close()
            steps = out.train.frames + out.eval.steps
            raw = time_raw_substeps(make_env, steps * substeps)
            report.update(
                cell_wall_s=out.wall_time,
                env_steps=steps,
                substeps=steps * substeps,
                raw_physics_s=raw,
                cell_over_raw=out.wall_time / raw,
                learn_s=out.train.learn_time,
                collect_s=out.train.collect_time,
            )
            print(
                f"\nbench ({task}, budget={cfg.budget.name}): {steps} env steps = {steps * substeps} substeps\n"
                f"  cell wall time            {out.wall_time:8.1f} s  (collection {out.train.collect_time:.1f} s, "
                f"PPO updates {out.train.learn_time:.1f} s)\n"
                f"  raw stepSimulation        {raw:8.1f} s  (same substeps, same scene, after a reset)\n"
                f"  ratio cell / raw physics  {report['cell_over_raw']:8.2f}",
                flush=True,
            )
        print(f"\nenv.step against the stepSimulation calls inside it ({task}, {ENV_STEPS} scripted-grasp steps):")
        for arm in ("kuka", "floating"):
            arm_cfg = _compose([*argv, f"sim.arm={arm}"], tmp)
            t = time_env_step(grasp_env_factory(arm_cfg, resolve_cell(arm_cfg)), grasp_strategy_of(arm_cfg))
            report[arm] = t
            print(
                f"  {arm:9s} env.step {t['env_step_ms']:6.3f} ms  physics {t['physics_ms']:6.3f} ms  "
                f"overhead {100 * t['overhead']:5.1f}%  (goal <= 25%)",
                flush=True,
            )
        report["floating_speedup"] = report["kuka"]["env_step_ms"] / report["floating"]["env_step_ms"]
        print(f"  floating arm is {report['floating_speedup']:.2f}x faster per env.step than the KUKA", flush=True)
        if not no_attempts:
            print(f"\ngrasp attempts (env=skill; prior: kg_prior=on, the strategy's own choices; random: "
                  f"kg_prior=off, uniform random actions; {ATTEMPTS} each):")
            report["attempts"] = {}
            for task in ("egg", "cube", "gear"):
                for arm, mode in itertools.product(("kuka", "floating"), ("prior", "random")):
                    prior = "on" if mode == "prior" else "off"
                    t = time_attempts(_compose([*argv, f"task={task}", "env=skill", f"kg_prior={prior}",
                                                f"sim.arm={arm}"], tmp), random=mode == "random")
                    report["attempts"][f"{task}/{arm}/{mode}"] = t
                    print(f"  {task:5s} {arm:9s} {mode:6s} {t['attempts_per_s']:6.2f} attempts/s  physics "
                          f"{t['physics_s_per_attempt']:6.3f} s/attempt  overhead {100 * t['overhead']:5.1f}%  "
                          f"(goal <= 10%)  {t['steps_per_attempt']:.0f} steps, success {t['success_rate']:.0%}",
                          flush=True)
    print(json.dumps(report), flush=True)
    return report


if __name__ == "__main__":
    main(sys.argv[1:])
