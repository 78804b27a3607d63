# SLURM through submitit (hydra-submitit-launcher): each cell a job of one array, submitted with
# sbatch from the login node; the sweep waits for them (keep it running, e.g. in tmux).
#   python -m kgad.run -m experiment=mechanisms hydra/launcher=slurm hydra.launcher.partition=cpu
# Every cell writes to one tracking store that all nodes reach: use tracking=server (make server on
# a host the nodes can reach, with --host 0.0.0.0 --allowed-hosts ...), not a SQLite file on a
# network file system. The jobs run this interpreter (the venv's python). Sizes below fit a paper-budget cell (about 10 min, 2 cores, < 4 GB);
# raise timeout_min for budget=long. Try the same sweep on one machine first: hydra/launcher=submitit_local.
defaults:
  - submitit_slurm

timeout_min: 120            # per cell; past it SLURM sends SIGTERM: the cell's run ends KILLED, a rerun redoes it
cpus_per_task: ${budget.train_workers}   # the collector's processes, a core each
mem_gb: 4
partition: null             # your cluster's CPU partition
array_parallelism: 64       # cells running at once
