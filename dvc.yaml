# The pipeline as DVC stages; each stage runs one Kedro pipeline, which logs an MLflow run.
# Parameters come from conf/base (what DVC tracks); `dvc exp run -S` edits those files.
stages:
  collect:
    cmd: kedro run --pipelines collect
    deps:
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/pipelines/collect
    params:
      - conf/base/parameters_collect.yml:
          - collect
    outs:
      - data/01_raw/blockpush
    metrics:
      - data/08_reporting/blockpush/collect_metrics.json:
          cache: false

  ingest:
    cmd: kedro run --pipelines ingest
    deps:
      - data/01_raw/blockpush
      - src/cbet_pipeline/data
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/datasets.py
      - src/cbet_pipeline/pipelines/ingest
    params:
      - conf/base/parameters_ingest.yml:
          - ingest
    outs:
      - data/02_intermediate/blockpush
      - data/08_reporting/blockpush/ingest_report.json:
          cache: false
      - data/08_reporting/blockpush/play_data.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/ingest_metrics.json:
          cache: false
