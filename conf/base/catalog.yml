# Every path of the project lives here. One dataset today: `blockpush`.

# ---------------------------------------------------------------- collect
raw_recordings:
  type: cbet_pipeline.datasets.RecordingsDataset
  path: data/01_raw/blockpush

collect_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/collect_metrics.json

collect_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: collect

# ---------------------------------------------------------------- ingest
steps:
  type: cbet_pipeline.datasets.ArrowParquetDataset
  filepath: data/02_intermediate/blockpush/steps.parquet
  row_group_size: 65536

episodes:
  type: cbet_pipeline.datasets.ArrowParquetDataset
  filepath: data/02_intermediate/blockpush/episodes.parquet

ingest_report:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/ingest_report.json

ingest_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/ingest_metrics.json

ingest_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ingest

play_data_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/play_data.png
    save_args:
      dpi: 110
