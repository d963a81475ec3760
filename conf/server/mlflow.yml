# `kedro run --env server`: runs, their artifacts and the registered models go to the shared
# MLflow server of `make mlflow-server` (scripts/mlflow_server.sh) instead of mlflow.db.
# Artifacts travel through the server (its experiments' locations are mlflow-artifacts:/...),
# so a client needs the URL only, never the server's disk. A server on another host or port
# (MLFLOW_HOST, MLFLOW_PORT): change both URIs. This block replaces base's `server` block;
# `tracking` and `ui` stay base's.
server:
  mlflow_tracking_uri: http://127.0.0.1:5000
  mlflow_registry_uri: http://127.0.0.1:5000
  credentials: null
  request_header_provider:
    type: null
    pass_context: False
    init_kwargs: {}
