# Paper scale (appendix table): 350 epochs at a constant learning rate of 1e-4.
blockpush:
  train_visual:
    optimization:
      epochs: 350
      lr: 0.0001
      lr_schedule: constant
