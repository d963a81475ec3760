# The kitchen's play from BeT's relay-kitchen arrays instead of the scripted recordings:
#   put observations_seq.npy, actions_seq.npy, existence_mask.npy (and onehot_goals.pth) in
#   data/01_raw/kitchen, then
#   kedro run --env import_bet --pipelines ingest,bins,train,evaluate --namespaces kitchen
# (the folder is the ingest stage's DVC dependency, as our own recordings are).
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.BetArraysDataset
  path: data/01_raw/kitchen
  fps: 12.5          # the relay-kitchen env's 0.08 s step
  time_axis: null    # found from the mask; 0 or 1 when the mask has no padding
