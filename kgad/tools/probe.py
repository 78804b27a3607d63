"""One scripted grasp of a design, reported as JSON.

``python -m kgad.tools.probe task=cube design.force=30 design.friction=0.5 seed=3``

Runs one scripted (non-learned) grasp — align, descend, close, lift, carry, place — with the given
design and prints one JSON object as the last line of stdout; logs go to stderr. It is how an
engineer checks a design in seconds, and how the tests check the physics. Any Hydra override of
the project's config applies (``task=``, ``design.*``, ``kg_prior=``, ``sim.arm=``, ``reward.*``,
``seed=``). A design outside its feasible range is simulated anyway, and reported as infeasible.
The grasp is scored with the evaluation yardstick (the config's reward, generic design-cost
ranges), whatever ``kg_prior`` is.

The JSON holds the design and its sources, ``reward`` and its ``reward_terms``, ``task_reward``
(the task terms: what the grasp achieved) and ``design_cost`` (the design-only terms), the
events (success, lifted, damaged, ...), ``peak_force``, ``tip_deflection`` (the fingers' beam
bending while grasped [m]), ``contact_at_reset`` and ``steps_to_grasp`` (null: never grasped).
Every number is finite; a non-finite design value is refused (exit 2).
"""

from __future__ import annotations

import json
import sys
from typing import Any

from kgad.console import stdout_to_stderr

#: Control steps a scripted grasp may take (a wide margin over what it needs).
PROBE_STEPS = 200


def probe(overrides: list[str]) -> dict[str, Any]:
    """Run the scripted grasp for the config given by ``overrides``; return the report."""
    from kgad.pipeline.config import compose_config

    cfg = compose_config(f"budget.max_episode_steps={PROBE_STEPS}", *overrides)  # a bad override: refused first
    from kgad.envs.reward import DESIGN_TERMS, TASK_TERMS
    from kgad.envs.scripted import ScriptedGrasp
    from kgad.pipeline.envs import EVAL, grasp_env_factory, grasp_strategy_of
    from kgad.pipeline.resolve import resolve_cell, violations

    res = resolve_cell(cfg, strict=False)
    env = grasp_env_factory(cfg, res, EVAL)()
    try:
        policy = ScriptedGrasp.for_env(env, grasp_strategy_of(cfg))
        obs, info = env.reset(seed=int(cfg.seed))
        policy.reset()
        totals = dict.fromkeys(info["reward_terms"], 0.0)
        reward = 0.0
        steps = 0
        done = False
        while not done:
            obs, r, terminated, truncated, info = env.step(policy(obs))
            reward += float(r)
            steps += 1
            for key, value in info["reward_terms"].items():
                totals[key] += float(value)
            done = terminated or truncated
    finally:
        env.close()
    problems = violations(res)
    report: dict[str, Any] = {
        "task": cfg.task.name,
        "seed": int(cfg.seed),
        "arm": str(cfg.sim.arm.value),
        "design": res.design.as_dict(),
        "sources": res.sources,
        "feasible": not problems,
        "violations": problems,
        "steps": steps,
        "reward": reward,
        "reward_terms": totals,
        "task_reward": sum(totals[n] for n in TASK_TERMS),
        "design_cost": sum(totals[n] for n in DESIGN_TERMS),
    }
    for key, value in info.items():
        if key == "feasible":  # the env's geometric wrap check; "feasible" above is the whole design's
            key = "geometric_feasible"
        if key != "reward_terms" and isinstance(value, bool | int | float | str):
            report[key] = value if isinstance(value, bool | str) else float(value)
    report["feasible"] = bool(report["feasible"] and report.get("geometric_feasible", True))
    report["steps_to_grasp"] = int(info["steps_to_grasp"]) or None
    return report


def main(argv: list[str]) -> int:
    if any(a in ("-h", "--help") for a in argv):
        print(__doc__)
        return 0
    try:
        with stdout_to_stderr():
            report = probe(argv)
    except Exception as err:  # noqa: BLE001 - a CLI: name the problem, exit non-zero
        from kgad.pipeline.config import composition_error

        cause = f" ({err.__cause__})" if err.__cause__ and str(err.__cause__) not in str(err) else ""
        print(f"kgad.tools.probe: {type(err).__name__}: {composition_error(err)}{cause}", file=sys.stderr)
        return 2
    print(json.dumps(report, sort_keys=True, allow_nan=False), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
