ingest:
  validation_fraction: 0.34   # so six episodes still give a validation split
