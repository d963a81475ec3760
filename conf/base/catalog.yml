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
# steps.parquet, episodes.parquet and ingest_report.json, published as one unit (a manifest
# written last, the folder swapped in at once): readers never see a mix of two ingests.
play_tables:
  type: cbet_pipeline.datasets.PlayTablesDataset
  path: data/02_intermediate/blockpush
  row_group_size: 65536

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

# ---------------------------------------------------------------- bins
action_bins:
  type: json.JSONDataset
  filepath: data/06_models/blockpush/bins/action_bins.json

action_bins_artifact:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: json.JSONDataset
    filepath: data/08_reporting/blockpush/action_bins.json

action_bins_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/action_bins.png

bins_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: bins

# ---------------------------------------------------------------- train
cbet_checkpoint:
  type: cbet_pipeline.datasets.LocalPathDataset
  filepath: data/06_models/blockpush/checkpoints/cbet_last.pt

cbet_policy:
  type: cbet_pipeline.datasets.PolicyDataset
  path: data/06_models/blockpush/cbet

train_history:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/train_history.json

train_loss_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/train_loss.png

train_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: train.final

train_metrics:   # final losses and timing (samples/s, wall time): kept out of the policy folder
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/train_metrics.json

cbet_model_registration:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/cbet_model_registration.json

# ---------------------------------------------------------------- evaluate
evaluation_video_dir:
  type: cbet_pipeline.datasets.LocalPathDataset
  filepath: data/08_reporting/blockpush/videos

evaluation_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/evaluation_metrics.json

evaluation_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ""   # plain names (heldout_goal_score, ...), the same in MLflow and `dvc metrics`

heldout_goal_set:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: json.JSONDataset
    filepath: data/08_reporting/blockpush/goal_set_heldout.json

train_goal_set:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: json.JSONDataset
    filepath: data/08_reporting/blockpush/goal_set_train.json

evaluation_rollouts:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/blockpush/evaluation_rollouts.csv
    save_args:
      index: false

evaluation_mode_confusion:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/blockpush/evaluation_mode_confusion.md

evaluation_trajectory_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/evaluation_trajectories.png

evaluation_confusion_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/evaluation_mode_confusion.png

# ---------------------------------------------------------------- encode (visual chain)
visual_encoder:
  type: cbet_pipeline.datasets.VisualEncoderDataset
  path: data/06_models/blockpush/visual_encoder

byol_history:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/byol_history.json

byol_loss_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/visual/byol_loss.png

step_features:
  type: cbet_pipeline.datasets.ArrowParquetDataset
  filepath: data/04_feature/blockpush/step_features.parquet
  row_group_size: 16384

step_feature_maps:   # every frame's ResNet feature map per camera (encode.map_stage), float16 .npy
  type: cbet_pipeline.datasets.FeatureMapsDataset
  path: data/04_feature/blockpush/feature_maps

encode_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/encode_metrics.json

encode_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: encode

representation_diagnostic_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/visual/representation_diagnostic.png

# ---------------------------------------------------------------- train_visual
visual_cbet_checkpoint:
  type: cbet_pipeline.datasets.LocalPathDataset
  filepath: data/06_models/blockpush/checkpoints_visual/visual_cbet_last.pt

visual_cbet_policy:
  type: cbet_pipeline.datasets.PolicyDataset
  path: data/06_models/blockpush/visual_cbet

visual_train_history:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/train_history.json

visual_train_loss_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/visual/train_loss.png

visual_train_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: train.final

visual_train_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/train_metrics.json

visual_cbet_model_registration:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/cbet_model_registration.json

# ---------------------------------------------------------------- evaluate_visual
# The same metric names as `evaluate` (heldout_goal_score, ...), in its own MLflow run and
# its own metrics file, so MLflow's compare view and `dvc metrics show` line the two up.
visual_evaluation_video_dir:
  type: cbet_pipeline.datasets.LocalPathDataset
  filepath: data/08_reporting/blockpush/visual/videos

visual_evaluation_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/visual/evaluation_metrics.json

visual_evaluation_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ""

visual_heldout_goal_set:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: json.JSONDataset
    filepath: data/08_reporting/blockpush/visual/goal_set_heldout.json

visual_train_goal_set:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: json.JSONDataset
    filepath: data/08_reporting/blockpush/visual/goal_set_train.json

visual_evaluation_rollouts:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/blockpush/visual/evaluation_rollouts.csv
    save_args:
      index: false

visual_evaluation_mode_confusion:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/blockpush/visual/evaluation_mode_confusion.md

visual_evaluation_trajectory_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/visual/evaluation_trajectories.png

visual_evaluation_confusion_plot:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/visual/evaluation_mode_confusion.png

# ---------------------------------------------------------------- compare (issue 5)
compare_goal_sets:
  type: json.JSONDataset
  filepath: data/07_model_output/blockpush/compare/goal_sets.json

"compare_{method}_dir":
  type: cbet_pipeline.datasets.LocalPathDataset
  filepath: data/07_model_output/blockpush/compare/{method}/runs

"compare_{method}_results":
  type: json.JSONDataset
  filepath: data/07_model_output/blockpush/compare/{method}/results.json

compare_table:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/blockpush/compare/comparison.csv
    save_args:
      index: false

compare_table_markdown:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/blockpush/compare/comparison.md

compare_chart:
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/blockpush/compare/comparison.png
    save_args:
      dpi: 110

compare_metrics:
  type: json.JSONDataset
  filepath: data/08_reporting/blockpush/compare/compare_metrics.json

compare_mlflow_metrics:
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: compare
