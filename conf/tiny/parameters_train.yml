blockpush:
  train:
    optimization:
      epochs: 2
      validation_batches: 2
    registered_model_name: cbet-blockpush-tiny
kitchen:
  train:
    model:
      n_layer: 1
      n_head: 2
      n_embd: 16
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-kitchen-tiny
fork:
  train:
    model:
      n_layer: 1
      n_head: 2
      n_embd: 16
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-fork-tiny

kitchen_visual:
  train:
    model:
      n_layer: 1
      n_head: 2
      n_embd: 16
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-kitchen-visual-state-tiny
