# Kedro reads this file (conf/logging.yml) for the project's logging.
version: 1
disable_existing_loggers: False

handlers:
  rich:
    class: kedro.logging.RichHandler
    rich_tracebacks: True
    show_path: False

loggers:
  kedro:
    level: INFO
  cbet_pipeline:
    level: INFO
  kedro_mlflow:
    level: WARNING

root:
  handlers: [rich]
