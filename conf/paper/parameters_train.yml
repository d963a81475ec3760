# Paper scale (appendix table): 350 epochs at a constant learning rate of 1e-4.
# Hours on 2 CPU cores; meant for a bigger machine.
blockpush:
  train:
    optimization:
      epochs: 350
      lr: 0.0001
      lr_schedule: constant
