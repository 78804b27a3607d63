# The root config of one design cell. Every group's options extend a schema in kgad/pipeline/config.py.
defaults:
  - config_schema
  - schema/thresholds@task.thresholds   # the task's event thresholds and design-check facts (kgad/envs/task.py)
  - task: egg
  - env: skill           # one step = one grasp attempt (env=control: one 20 Hz robot command)
  - algo: ppo
  - parameter: length
  - design: none
  - kg_prior: "on"        # quoted: bare on/off are YAML booleans
  - budget: quick
  - reward: default
  - success: default
  - tracking: sqlite
  - _self_                # before the experiment: an experiment file's root keys (seed, generic.*) override this file's
  - experiment: null
  - override hydra/launcher: cores   # joblib, as many cells at once as the cores hold (hydra/launcher=basic: one by one, in this process)

seed: 0

# Generic ranges and defaults of the design parameters, used without the knowledge graph
# (kg_prior=off): wide catalogue ranges of small two-finger electric grippers, not task-specific.
generic:
  length:   {lower: 0.03, upper: 0.20, default: 0.10}   # m
  force:    {lower: 0.5,  upper: 100.0, default: 20.0}  # N, total clamping force
  friction: {lower: 0.2,  upper: 1.6,  default: 0.8}    # pad-object coefficient
  stroke:   {lower: 0.02, upper: 0.15, default: 0.10}   # m

hydra:
  job:
    chdir: false
  help:   # --help: the groups a user picks from (not the schemas' internal group), then the config
    app_name: kgad.run
    template: |
      python -m kgad.run [group=option ...] [key=value ...]     one cell
      python -m kgad.run -m [group=a,b ...] [key=a,b ...]       a sweep of every combination

      == Configuration groups ==
      ${kgad_groups:}

      == Config (with the overrides given) ==
      $CONFIG
      Use --hydra-help for Hydra's own flags; README.md and docs/running.md say more.
  callbacks:
    sweep_run:   # a parent MLflow run per multirun: its cells, progress and ETA (kgad/pipeline/sweep.py)
      _target_: kgad.pipeline.sweep.SweepRun
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}_${task.name}_${parameter.name}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}_${task.name}_${algo.name}_${parameter.name}_kg${kg_prior.name}
