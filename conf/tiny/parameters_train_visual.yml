train_visual:
  optimization:
    epochs: 1
    validation_batches: 2
  registered_model_name: cbet-blockpush-visual-tiny
