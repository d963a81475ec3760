# Play from LeRobot v3 folders (meta/info.json, meta/episodes/, data/chunk-*/file-*.parquet,
# videos/<key>/chunk-*/file-*.mp4): put a folder at data/01_raw/imported/<dataset>, then either
#   kedro run --env import_lerobot --pipelines ingest,bins,train,evaluate --namespaces kitchen
# or, through DVC, set `<dataset>: {run_options: --env import_lerobot, source: data/01_raw/imported/<dataset>}`
# under `sources` in dvc.yaml and `dvc repro evaluate@<dataset>`. The keys name the LeRobot
# features that are the dataset's state, action and cameras.
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.LeRobotSourceDataset
  path: data/01_raw/imported/kitchen
  state_key: observation.state   # the kitchen's 89-D state and 9-D action
  action_key: action

blockpush.raw_recordings:
  type: cbet_pipeline.datasets.foreign.LeRobotSourceDataset
  path: data/01_raw/imported/blockpush
  state_key: observation.state   # block push's 16-D state and 2-D action
  action_key: action
  camera_keys:                   # our camera -> its video feature (videos are read, never resampled)
    overhead: observation.images.overhead
    front: observation.images.front
