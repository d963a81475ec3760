# The kitchen's play from a local Minari dataset (e.g. the paper's D4RL/kitchen/mixed-v2):
#   copy the dataset folder to data/01_raw/kitchen/D4RL/kitchen/mixed-v2 (a Minari datasets
#   root, so the ingest stage's DVC dependency covers it), then
#   kedro run --env import_minari --pipelines ingest,bins,train,evaluate --namespaces kitchen
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.MinariSourceDataset
  dataset_id: D4RL/kitchen/mixed-v2
  datasets_path: data/01_raw/kitchen   # null: $MINARI_DATASETS_PATH
  fps: 12.5
