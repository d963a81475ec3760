# Paper scale for the comparison: the paper's schedule for every transformer method.
blockpush:
  compare:
    common:
      optimization:
        epochs: 350
        lr: 0.0001
        lr_schedule: constant
kitchen:
  compare:
    common:
      optimization:
        epochs: 50
        lr: 0.0001
        lr_schedule: constant
