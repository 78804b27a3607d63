# The default launcher of a sweep (-m): joblib's worker processes, as many cells at once as this
# machine's cores hold, each cell taking budget.train_workers of them (kgad.pipeline.config.parallel_cells:
# on 2 cores, 2 smoke cells or 1 paper cell at a time). A cell that crashes its process (a
# segfault) loses that cell, not the sweep. Measured on 2 cores: make bench-sweep.
defaults:
  - joblib

n_jobs: ${kgad_jobs:${budget.train_workers}}
