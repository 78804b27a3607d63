# MLflow tracking server on PostgreSQL (start it with `make server`, or python -m kgad.tracking.server):
# cells on several machines or in several processes write to one store. On another machine use
# tracking.uri=http://<server host>:5000 (the server started with --host 0.0.0.0 --allowed-hosts ...).
defaults:
  - /schema/tracking@_here_

uri: http://127.0.0.1:5000
