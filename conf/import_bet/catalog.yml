# The kitchen's play from BeT's relay-kitchen arrays instead of the scripted recordings:
#   put observations_seq.npy, actions_seq.npy, existence_mask.npy (and onehot_goals.pth) in
#   data/01_raw/imported/kitchen, then either
#   kedro run --env import_bet --pipelines ingest,bins,train,evaluate --namespaces kitchen
# or, through DVC, set `kitchen: {run_options: --env import_bet, source: data/01_raw/imported/kitchen}` under
# `sources` in dvc.yaml and `dvc repro evaluate@kitchen` (the folder is then the ingest stage's
# dependency; the collect stage does not run).
kitchen.raw_recordings:
  type: cbet_pipeline.datasets.foreign.BetArraysDataset
  path: data/01_raw/imported/kitchen
  fps: 12.5          # the relay-kitchen env's 0.08 s step
  time_axis: null    # found from the mask; 0 or 1 when the mask has no padding
