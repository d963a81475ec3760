# Every path of the project lives here, once for every dataset: each dataset is a Kedro
# namespace of the same pipelines (`blockpush.play_tables` -> data/02_intermediate/blockpush).
# The datasets themselves are described in code: cbet_pipeline.envs.registry.

"{dataset}.dataset_description":
  type: cbet_pipeline.datasets.description.DatasetDescriptionDataset
  name: "{dataset}"

# ---------------------------------------------------------------- collect
"{dataset}.raw_recordings":
  type: cbet_pipeline.datasets.recordings.RecordingsDataset
  metadata:
    kedro-viz:
      layer: raw
  path: data/01_raw/{dataset}

"{dataset}.collect_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/collect_metrics.json

"{dataset}.collect_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: collect

# ---------------------------------------------------------------- ingest
# steps.parquet, episodes.parquet and ingest_report.json, published as one unit (a manifest
# written last, the folder swapped in at once): readers never see a mix of two ingests.
"{dataset}.play_tables":
  type: cbet_pipeline.datasets.tables.PlayTablesDataset
  metadata:
    kedro-viz:
      layer: intermediate
  path: data/02_intermediate/{dataset}
  row_group_size: 65536

"{dataset}.ingest_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/ingest_metrics.json

"{dataset}.ingest_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ingest

# ---------------------------------------------------------------- export (`kedro run --pipelines export`)
# The ingested tables in the field's formats (README, "Bring your own data").
"{dataset}.minari_export":
  type: cbet_pipeline.datasets.foreign.MinariExportDataset
  dataset_id: cbet/{dataset}/play-v0
  datasets_path: data/09_export/{dataset}/minari   # a Minari root: MINARI_DATASETS_PATH=... minari.load_dataset(id)
  data_format: hdf5

"{dataset}.lerobot_export":
  type: cbet_pipeline.datasets.foreign.LeRobotExportDataset
  path: data/09_export/{dataset}/lerobot   # cameras as observation.images.<camera>
  video:
    codec: libsvtav1   # lerobot's own: AV1, yuv420p, crf 30, a keyframe every 2 frames (34.1 dB on block push);
    crf: 30            # codec libx264rgb with crf 0 (and preset ultrafast) is lossless
    gop: 2

"{dataset}.play_data_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/play_data.png
    save_args:
      dpi: 110

# ---------------------------------------------------------------- bins
"{dataset}.action_bins":
  type: cbet_pipeline.datasets.bins.ActionBinsDataset
  metadata:
    kedro-viz:
      layer: models
  filepath: data/06_models/{dataset}/bins/action_bins.json

"{dataset}.action_bins_artifact":   # the same bins, logged to the run
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: cbet_pipeline.datasets.bins.ActionBinsDataset
    filepath: data/08_reporting/{dataset}/action_bins.json

"{dataset}.action_bins_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/action_bins.png

"{dataset}.bins_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: bins

# ---------------------------------------------------------------- train
"{dataset}.cbet_checkpoint":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: models
  filepath: data/06_models/{dataset}/checkpoints/cbet_last.pt

"{dataset}.cbet_policy":
  type: cbet_pipeline.datasets.policy.PolicyDataset
  metadata:
    kedro-viz:
      layer: models
  path: data/06_models/{dataset}/cbet

"{dataset}.train_history":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/train_history.json

"{dataset}.train_loss_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/train_loss.png

"{dataset}.train_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: train.final

"{dataset}.train_metrics":   # final losses and timing (samples/s, wall time): kept out of the policy folder
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/train_metrics.json

"{dataset}.cbet_model_registration":   # saving it logs the policy to MLflow as a model and registers it
  type: cbet_pipeline.datasets.tracking.PolicyRegistrationDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/cbet_model_registration.json

# ---------------------------------------------------------------- evaluate
"{dataset}.evaluation_video_dir":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/videos

"{dataset}.evaluation_videos":   # the videos written to evaluation_video_dir, logged to the run
  type: cbet_pipeline.datasets.tracking.ArtifactFolderDataset
  metadata:
    kedro-viz:
      layer: reporting
  artifact_path: videos

"{dataset}.evaluation_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/evaluation_metrics.json

"{dataset}.evaluation_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ""   # plain names (heldout_goal_score, ...), the same in MLflow and `dvc metrics`

"{dataset}.heldout_goal_set":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: cbet_pipeline.datasets.goals.GoalSetDataset
    filepath: data/08_reporting/{dataset}/goal_set_heldout.json

"{dataset}.train_goal_set":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: cbet_pipeline.datasets.goals.GoalSetDataset
    filepath: data/08_reporting/{dataset}/goal_set_train.json

"{dataset}.evaluation_rollouts":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/{dataset}/evaluation_rollouts.csv
    save_args:
      index: false

"{dataset}.evaluation_mode_confusion":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/{dataset}/evaluation_mode_confusion.md

"{dataset}.evaluation_trajectory_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/evaluation_trajectories.png

"{dataset}.evaluation_confusion_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/evaluation_mode_confusion.png

# ---------------------------------------------------------------- encode (visual chain)
"{dataset}.visual_encoder":
  type: cbet_pipeline.datasets.encoders.VisualEncoderDataset
  metadata:
    kedro-viz:
      layer: models
  path: data/06_models/{dataset}/visual_encoder

"{dataset}.byol_history":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/byol_history.json

"{dataset}.byol_loss_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/visual/byol_loss.png

# one row per steps row: the cameras' pooled embeddings and proprio, as an uncompressed Arrow
# file that training maps into memory (features larger than RAM train under a memory cap)
"{dataset}.step_features":
  type: cbet_pipeline.datasets.tables.MappedArrowDataset
  metadata:
    kedro-viz:
      layer: feature
  filepath: data/04_feature/{dataset}/step_features.arrow

"{dataset}.step_feature_maps":   # every frame's ResNet feature map per camera (encode.map_stage), float16 .npy
  type: cbet_pipeline.datasets.encoders.FeatureMapsDataset
  metadata:
    kedro-viz:
      layer: feature
  path: data/04_feature/{dataset}/feature_maps

"{dataset}.encode_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/encode_metrics.json

"{dataset}.encode_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: encode

"{dataset}.representation_diagnostic_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/visual/representation_diagnostic.png

# ---------------------------------------------------------------- train_visual
"{dataset}.visual_cbet_checkpoint":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: models
  filepath: data/06_models/{dataset}/checkpoints_visual/visual_cbet_last.pt

"{dataset}.visual_cbet_policy":
  type: cbet_pipeline.datasets.policy.PolicyDataset
  metadata:
    kedro-viz:
      layer: models
  path: data/06_models/{dataset}/visual_cbet

"{dataset}.visual_train_history":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/train_history.json

"{dataset}.visual_train_loss_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/visual/train_loss.png

"{dataset}.visual_train_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: train.final

"{dataset}.visual_train_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/train_metrics.json

"{dataset}.visual_cbet_model_registration":   # saving it logs the policy to MLflow as a model and registers it
  type: cbet_pipeline.datasets.tracking.PolicyRegistrationDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/cbet_model_registration.json

# ---------------------------------------------------------------- evaluate_visual
# The same metric names as `evaluate` (heldout_goal_score, ...), in its own MLflow run and
# its own metrics file, so MLflow's compare view and `dvc metrics show` line the two up.
"{dataset}.visual_evaluation_video_dir":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/videos

"{dataset}.visual_evaluation_videos":   # the videos written to visual_evaluation_video_dir, logged to the run
  type: cbet_pipeline.datasets.tracking.ArtifactFolderDataset
  metadata:
    kedro-viz:
      layer: reporting
  artifact_path: videos

"{dataset}.visual_evaluation_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual/evaluation_metrics.json

"{dataset}.visual_evaluation_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ""

"{dataset}.visual_heldout_goal_set":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: cbet_pipeline.datasets.goals.GoalSetDataset
    filepath: data/08_reporting/{dataset}/visual/goal_set_heldout.json

"{dataset}.visual_train_goal_set":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: cbet_pipeline.datasets.goals.GoalSetDataset
    filepath: data/08_reporting/{dataset}/visual/goal_set_train.json

"{dataset}.visual_evaluation_rollouts":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/{dataset}/visual/evaluation_rollouts.csv
    save_args:
      index: false

"{dataset}.visual_evaluation_mode_confusion":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/{dataset}/visual/evaluation_mode_confusion.md

"{dataset}.visual_evaluation_trajectory_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/visual/evaluation_trajectories.png

"{dataset}.visual_evaluation_confusion_plot":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/visual/evaluation_mode_confusion.png

# ---------------------------------------------------------------- evaluate_visual_scenes
# The visual policy on evaluate_visual's training goals again, in changed scenes (distractors).
"{dataset}.visual_scenes_video_dir":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual_scenes/videos

"{dataset}.visual_scenes_videos":
  type: cbet_pipeline.datasets.tracking.ArtifactFolderDataset
  metadata:
    kedro-viz:
      layer: reporting
  artifact_path: videos

"{dataset}.visual_scenes_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/visual_scenes/evaluation_metrics.json

"{dataset}.visual_scenes_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: ""

"{dataset}.visual_scenes_rollouts":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/{dataset}/visual_scenes/evaluation_rollouts.csv
    save_args:
      index: false

"{dataset}.visual_scenes_tables":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/{dataset}/visual_scenes/evaluation_tables.md

# ---------------------------------------------------------------- compare (issue 5)
"{dataset}.compare_goal_sets":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare/goal_sets.json

"{dataset}.compare_{method}_dir":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare/{method}/runs

"{dataset}.compare_{method}_results":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare/{method}/results.json

"{dataset}.compare_table":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/{dataset}/compare/comparison.csv
    save_args:
      index: false

"{dataset}.compare_table_markdown":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/{dataset}/compare/comparison.md

"{dataset}.compare_chart":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/compare/comparison.png
    save_args:
      dpi: 110

"{dataset}.compare_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/compare/compare_metrics.json

"{dataset}.compare_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: compare

# ---------------------------------------------------------------- compare_visual: the methods on camera features
"{dataset}.compare_visual_goal_sets":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare_visual/goal_sets.json

"{dataset}.compare_visual_{method}_dir":
  type: cbet_pipeline.datasets.paths.LocalPathDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare_visual/{method}/runs

"{dataset}.compare_visual_{method}_results":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: model_output
  filepath: data/07_model_output/{dataset}/compare_visual/{method}/results.json

"{dataset}.compare_visual_table":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: pandas.CSVDataset
    filepath: data/08_reporting/{dataset}/compare_visual/comparison.csv
    save_args:
      index: false

"{dataset}.compare_visual_table_markdown":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: text.TextDataset
    filepath: data/08_reporting/{dataset}/compare_visual/comparison.md

"{dataset}.compare_visual_chart":
  type: kedro_mlflow.io.artifacts.MlflowArtifactDataset
  metadata:
    kedro-viz:
      layer: reporting
  dataset:
    type: matplotlib.MatplotlibDataset
    filepath: data/08_reporting/{dataset}/compare_visual/comparison.png
    save_args:
      dpi: 110

"{dataset}.compare_visual_metrics":
  type: json.JSONDataset
  metadata:
    kedro-viz:
      layer: reporting
  filepath: data/08_reporting/{dataset}/compare_visual/compare_metrics.json

"{dataset}.compare_visual_mlflow_metrics":
  type: kedro_mlflow.io.metrics.MlflowMetricsHistoryDataset
  prefix: compare_visual
