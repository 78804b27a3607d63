# A local Ray cluster started by the sweep (hydra-ray-launcher): each cell is a Ray task.
#   python -m kgad.run -m seed=1,2,3 hydra/launcher=ray_local
# Joining a running cluster instead: hydra.launcher.ray.init.address=<head>:6379 (then the cluster's
# own settings hold). Ray's state goes to /tmp/ray (its temp folder), its token authentication
# to a token in the sweep's folder (kgad.pipeline.sweep), nothing to the home folder.
defaults:
  - ray

ray:
  init:
    address: null
    include_dashboard: false   # no web dashboard (a port and a process per sweep)
    num_cpus: null             # Ray's logical CPUs: all of this machine's
    log_to_driver: true        # the cells' progress lines reach the sweep's terminal
  remote:
    num_cpus: ${budget.train_workers}   # a cell's collector processes each take a core
