# The kitchen's play from a local Minari dataset (e.g. the paper's D4RL/kitchen/mixed-v2):
#   copy the dataset folder to data/01_raw/imported/kitchen/D4RL/kitchen/mixed-v2 (a Minari
#   datasets root), then either
#   kedro run --env import_minari --pipelines ingest,bins,train,evaluate --namespaces kitchen
# or, through DVC, set `kitchen: {run_options: --env import_minari, source: data/01_raw/imported/kitchen}`
# under `sources` in dvc.yaml and `dvc repro evaluate@kitchen`.
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.MinariSourceDataset
  dataset_id: D4RL/kitchen/mixed-v2
  datasets_path: data/01_raw/imported/kitchen   # null: $MINARI_DATASETS_PATH
  fps: 12.5
