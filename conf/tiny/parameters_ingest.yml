blockpush:
  ingest:
    validation_fraction: 0.34   # so six episodes still give a validation split
    split_seed: 4               # episodes 0 and 3 (both solved) are held out
kitchen:
  ingest:
    validation_fraction: 0.0    # the held-out combination's episodes are the validation split
fork:
  ingest:
    validation_fraction: 0.34
    split_seed: 4               # episodes 0 and 3 (one per route) are held out

kitchen_visual:
  ingest:
    validation_fraction: 0.0    # the held-out plan's episode is the validation split
