"""Where runs are recorded: the run contract, the MLflow store, its URI checks, the server, the archive."""
