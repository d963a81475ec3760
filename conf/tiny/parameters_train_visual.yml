train_visual:
  proprio_repeat: 4
  model:
    keypoints: 4
  optimization:
    epochs: 1
    validation_batches: 2
  registered_model_name: cbet-blockpush-visual-tiny
