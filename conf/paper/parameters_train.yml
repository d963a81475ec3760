# Paper scale (appendix table): 350 epochs at a constant learning rate of 1e-4.
# Hours on 2 CPU cores; meant for a bigger machine.
blockpush:
  train:
    optimization:
      epochs: 350
      lr: 0.0001
      lr_schedule: constant
# The paper's kitchen model and schedule: 6 layers, 6 heads, 120 wide, 50 epochs at 1e-4.
kitchen:
  train:
    model:
      n_layer: 6
      n_head: 6
      n_embd: 120
      # The paper's goal: the whole future frame, the arm's joints too (base: the objects' only).
      goal_keep: observation   # obs_keep's 30 dims
    optimization:
      epochs: 50
      lr: 0.0001
      lr_schedule: constant
