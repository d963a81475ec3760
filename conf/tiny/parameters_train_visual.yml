# The tiny visual chain exercises the keypoint policy (the default `cbet` is covered by unit tests).
blockpush:
  train_visual:
    architecture: keypoint_cbet
    proprio_repeat: 4
    head_pretraining_steps: 3
    model:
      keypoints: 4
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-blockpush-visual-tiny
fork:
  train_visual:
    model:
      n_layer: 1
      n_head: 2
      n_embd: 16
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-fork-visual-tiny

kitchen_visual:
  train_visual:
    model:
      n_layer: 1
      n_head: 2
      n_embd: 16
    optimization:
      epochs: 1
      validation_batches: 2
    registered_model_name: cbet-kitchen-visual-tiny
