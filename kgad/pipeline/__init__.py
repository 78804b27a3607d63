"""One cell from config to MLflow run: config types, design resolution, env factories, identity, the run, its summary."""
