"""``python -m kgad.tools.bench.learners``: each learner's training speed, and PPO against Stable-Baselines3.

All on this machine, in one run, on the same environment factory (the cell's training env):

1. **PPO against Stable-Baselines3.** Our PPO and SB3's PPO train for the same frames with the same
   hyperparameters (n_steps = frames per batch, minibatch, epochs, learning rate, clipping, GAE,
   coefficients, a 64x64 tanh MLP), SB3 with 1 env (``DummyVecEnv``) and with 2 envs
   (``SubprocVecEnv``, n_steps halved per env so an update still sees one batch); the reference is
   the faster SB3 configuration. Printed with the ratio ours / SB3 and ours / the physics inside
   our frames (the stepSimulation calls), with the parts.
2. **Every learner** (PPO, SAC, TD3, DDPG): frames per second of collection and gradient steps per
   second of learning, with the update-to-data ratio.

SB3 is a benchmark extra, never a runtime dependency: ``make bench`` installs it with ``--no-deps``
so the torch pin holds. Usage: ``python -m kgad.tools.bench.learners [--frames N] [hydra overrides]``;
the last stdout line is JSON.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from typing import Any

from kgad.algos import LEARNERS, train
from kgad.algos.runtime import torch_threads
from kgad.pipeline.config import Config, compose_config
from kgad.pipeline.envs import TRAIN, make_env_factory
from kgad.pipeline.resolve import resolve_cell


def _cfg(overrides: list[str], tmp: str) -> Config:
    return compose_config(f"tracking.uri=sqlite:///{tmp}/b.db", *overrides)


def sb3_ppo(make_env, algo: dict[str, Any], frames: int, batch: int, n_envs: int, seed: int) -> dict[str, Any]:
    """SB3's PPO with our hyperparameters on ``n_envs`` copies of the env; wall time and parts."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv
    from torch import nn

    vec_cls = DummyVecEnv if n_envs == 1 else SubprocVecEnv
    tic = time.perf_counter()  # like ours: building the envs (and their processes) counts
    env = make_vec_env(make_env, n_envs=n_envs, seed=seed, vec_env_cls=vec_cls)
    model = PPO(
        "MlpPolicy", env, n_steps=batch // n_envs, batch_size=algo["minibatch_size"], n_epochs=algo["num_epochs"],
        learning_rate=algo["lr"], gamma=algo["gamma"], gae_lambda=algo["gae_lambda"], clip_range=algo["clip_epsilon"],
        ent_coef=algo["entropy_coef"], vf_coef=algo["critic_coef"], max_grad_norm=algo["max_grad_norm"],
        policy_kwargs={"net_arch": list(algo["hidden_sizes"]), "activation_fn": nn.Tanh}, device="cpu", seed=seed,
        verbose=0,
    )
    model.learn(total_timesteps=frames)
    wall = time.perf_counter() - tic
    physics = float(sum(env.get_attr("physics_time")))
    env.close()
    return {"wall_s": wall, "physics_s": physics}


def main(argv: list[str]) -> dict[str, Any]:
    parser = argparse.ArgumentParser(prog="python -m kgad.tools.bench.learners")
    parser.add_argument("--frames", type=int, default=40960,
                        help="PPO frames per run (default: a paper cell's 40 batches of 1024)")
    parser.add_argument("--off-policy-frames", type=int, default=2048)
    args, overrides = parser.parse_known_args(argv)
    report: dict[str, Any] = {"learners": {}}
    with tempfile.TemporaryDirectory(prefix="kgad-bench-") as tmp:
        cfg = _cfg(["task=cube", *overrides], tmp)
        res = resolve_cell(cfg)
        make_env = make_env_factory(cfg, res, TRAIN)
        batch = int(cfg.budget.frames_per_batch)

        # -- 1. PPO: ours against SB3 ----------------------------------------------------------
        algo: dict[str, Any] = dataclasses.asdict(cfg.algo)
        workers = int(cfg.budget.train_workers)
        tic = time.perf_counter()
        ours = train(make_env, algo, total_frames=args.frames, frames_per_batch=batch, seed=0, workers=workers,
                     progress=False)
        wall = time.perf_counter() - tic
        collect = ours.collect_time
        setup = max(0.0, wall - collect - ours.learn_time)
        report["ppo_ours"] = {"wall_s": wall, "physics_s": ours.physics_time, "learn_s": ours.learn_time,
                              "collect_s": collect, "setup_s": setup, "workers": workers}
        print(f"\nPPO, {cfg.task.name}, {args.frames} frames, batch {batch} ({cfg.sim.arm.value} arm):\n"
              f"  ours        {wall:7.1f} s = collection {collect:.1f} ({workers} worker process(es); physics "
              f"{ours.physics_time:.1f} summed over them) + learning {ours.learn_time:.1f} + envs/workers set-up "
              f"{setup:.1f}", flush=True)
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            print("  Stable-Baselines3 is not installed: make bench installs it (pip install --no-deps "
                  "stable-baselines3)", flush=True)
        else:
            with torch_threads(1):  # SB3 on one thread too, like ours: small networks gain nothing from more
                for n_envs in (1, 2):
                    r = sb3_ppo(make_env, algo, args.frames, batch, n_envs, seed=0)
                    report[f"ppo_sb3_{n_envs}env"] = r
                    kind = "DummyVecEnv" if n_envs == 1 else "SubprocVecEnv"
                    print(f"  SB3 {n_envs} env{'s' if n_envs > 1 else ' '}  {r['wall_s']:7.1f} s  ({kind}; physics "
                          f"{r['physics_s']:.1f} summed over the envs)", flush=True)
            best = min(report["ppo_sb3_1env"]["wall_s"], report["ppo_sb3_2env"]["wall_s"])
            report["ours_over_sb3"] = wall / best
            print(f"  ratio ours / best SB3     {report['ours_over_sb3']:6.2f}  (goal <= 0.8)", flush=True)
        report["ours_over_physics"] = wall / max(ours.physics_time, 1e-9)
        print(f"  ratio ours / its physics  {report['ours_over_physics']:6.2f}  (goal <= 1.3)", flush=True)

        # -- 2. every learner: collection frames/s, gradient steps/s --------------------------------
        print("\nlearners (collection frames/s, gradient steps/s of learning):", flush=True)
        for name in LEARNERS:
            learner = _cfg(["task=cube", f"algo={name}", *overrides], tmp)
            spec: dict[str, Any] = dataclasses.asdict(learner.algo)
            frames = args.frames if name == "ppo" else args.off_policy_frames
            if name != "ppo":
                spec["init_random_frames"] = min(int(spec["init_random_frames"]), frames // 4)
            trained = train(make_env, spec, total_frames=frames, frames_per_batch=batch if name == "ppo" else 256,
                            seed=0, workers=workers, progress=False)
            row = {"frames_per_s": trained.frames / max(trained.collect_time, 1e-9),
                   "gradient_steps_per_s": trained.gradient_steps / max(trained.learn_time, 1e-9),
                   "gradient_steps": trained.gradient_steps, "frames": trained.frames,
                   "update_to_data": trained.gradient_steps / max(trained.frames, 1)}
            report["learners"][name] = row
            print(f"  {name:5s} {row['frames_per_s']:8.0f} frames/s  {row['gradient_steps_per_s']:8.0f} gradient "
                  f"steps/s  ({trained.gradient_steps} steps over {trained.frames} frames)", flush=True)
    print(json.dumps(report, allow_nan=False), flush=True)
    return report


if __name__ == "__main__":
    main(sys.argv[1:])
