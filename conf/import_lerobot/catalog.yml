# The kitchen's play from a LeRobot v3 folder (states and actions; videos not read yet):
#   put the folder (meta/info.json, meta/episodes/, data/chunk-*/file-*.parquet) at
#   data/01_raw/kitchen, then
#   kedro run --env import_lerobot --pipelines ingest,bins,train,evaluate --namespaces kitchen
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.LeRobotSourceDataset
  path: data/01_raw/kitchen
  state_key: observation.state   # the features that are the kitchen's 89-D state and 9-D action
  action_key: action
