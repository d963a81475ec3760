server:
  mlflow_tracking_uri: sqlite:///mlflow.db   # MLflow 3.18 refuses the old file store
  mlflow_registry_uri: null
  credentials: null
  request_header_provider:
    type: null
    pass_context: False
    init_kwargs: {}

tracking:
  disable_tracking:
    disable_autologging: True
    pipelines: []
  experiment:
    name: cbet_pipeline
    create_experiment_kwargs:
      artifact_location: null
      tags: null
    restore_if_deleted: True
  run:
    id: null
    name: null       # the pipeline's name: one run per stage
    nested: True
  params:
    dict_params:
      flatten: True
      recursive: True
      sep: "."
    long_params_strategy: truncate

ui:
  port: "5000"
  host: "127.0.0.1"
