# MLflow over a SQLite file in the working directory (TrackingConfig's default; MLflow 3 refuses the
# plain file store). For several machines point uri at a tracking server: tracking=server.
defaults:
  - /schema/tracking@_here_
