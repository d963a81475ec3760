blockpush:
  train:
    optimization:
      epochs: 2
      validation_batches: 2
    registered_model_name: cbet-blockpush-tiny
