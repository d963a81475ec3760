# C-BeT on block push: the paper's hyperparameters (their appendix table) unless noted.
blockpush:
  train:
    model:
      conditioning: goal        # goal tokens prepended before the observation window
      window: 5                 # T, current frames (paper 5; the authors' code uses 3)
      goal_length: 3            # G, future conditional frames
      n_layer: 4
      n_head: 4
      n_embd: 72
      dropout: 0.1
      focal_gamma: 2.0
      offset_loss_scale: 100000.0   # block-push actions are tiny (1e5 as the authors)
      obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]   # target dims zeroed, as the authors do
      goal_keep: [0, 1, 3, 4]                    # condition on the blocks' xy only
    goal_rule: episode_end      # block push: the episode's last G frames; or random_future
    temperature: 1.0            # sampling temperature of the policy (1 = the authors' sampling)
    # Optimisation sized for the main job on 2 CPU cores (about 10 minutes of training): the
    # paper's 350 epochs at a constant 1e-4 take hours here, so this warms up to 1e-3 and
    # decays it on a cosine: the comparison's schedule, whose three seeds held out 0.93, 0.90,
    # 0.89. `kedro run --env paper` restores the paper's schedule. Shorter schedules sit on the
    # curve's steep part, where another CPU's rounding moves the score (docs/performance.md):
    # 20 epochs at 2e-3 held out 0.935 on one machine and 0.695 / 0.655 (seeds 0 / 1) on another,
    # same code and data; 25 epochs 0.865 at 2e-3, 0.845 at 1e-3 (seed 0).
    optimization:
      epochs: 35
      batch_size: 64
      lr: 0.001
      lr_schedule: cosine
      warmup_steps: 1000
      weight_decay: 0.1
      betas: [0.9, 0.95]
      grad_clip: 1.0
      seed: 0
      num_threads: 1            # at this width a second thread slows the step (2,345 against 1,620 samples/s, docs/performance.md)
      validation_batches: 50
      device: auto              # a CUDA device when there is one (each rank its LOCAL_RANK's), else cpu
      precision: auto           # bfloat16 autocast on CUDA, float32 on the CPU
    registered_model_name: cbet-blockpush
    # Data-parallel workers on this machine (PyTorch DDP via its elastic launcher; gloo on the
    # CPU, nccl on GPUs). Each takes 1/N of every batch; give each num_threads / N threads.
    distributed:
      nproc_per_node: 1

# C-BeT on the kitchen. The paper's model (6 layers, 6 heads, 120 wide) is `--env paper`;
# this default is sized so the kitchen main job fits about 45 minutes on 2 cores.
kitchen:
  train:
    model:
      conditioning: goal
      window: 10                # T, current frames (paper)
      goal_length: 10           # G, future conditional frames (paper)
      n_layer: 4
      n_head: 4
      n_embd: 96
      dropout: 0.1
      focal_gamma: 2.0
      offset_loss_scale: 1000.0 # the paper's kitchen scale
      obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]   # the env's noisy observation: robot qpos 9 + objects 21
      # The goal is the objects' 21 joints, not the arm's: a goal by outcome ("microwave open,
      # kettle moved") is then in distribution, and recorded goals still score 3.0 (one seed:
      # 3.03 by outcome against 2.60 for full-state goals; docs/outcome-goals.md). The paper's
      # full future frame: `goal_keep: observation` (obs_keep's dims), as in conf/paper.
      goal_keep: outcome
    goal_rule: random_future    # goals relabelled from the same episode's future
    temperature: 0.5            # bin sampling at eval; 1.0 (the authors) -> 0.5: held out 2.53 -> 3.01 (docs/results.md)
    optimization:
      epochs: 12
      batch_size: 64
      lr: 0.001
      lr_schedule: cosine
      warmup_steps: 1000
      weight_decay: 0.1
      betas: [0.9, 0.95]
      grad_clip: 1.0
      seed: 0
      num_threads: 2
      validation_batches: 50
    registered_model_name: cbet-kitchen
    distributed:
      nproc_per_node: 1

# C-BeT on the fork road's states (x, y, heading, speed; goals: x, y), the reference for the
# visual chain, which is the paper's experiment (parameters_train_visual.yml).
fork:
  train:
    model:
      conditioning: goal
      window: 5                 # T, current frames (0.5 s at 10 Hz)
      goal_length: 3            # G, future conditional frames
      n_layer: 4
      n_head: 4
      n_embd: 72
      dropout: 0.1
      focal_gamma: 2.0
      offset_loss_scale: 100.0  # actions in [-1, 1]
      obs_keep: [0, 1, 2, 3]    # x, y, heading, speed: never the route flags
      goal_keep: [0, 1]         # where the goal frame is
      goal_dropout: 0.1         # 1 batch in 10 without its goal: held out 0.875 -> 0.892, and the goal-removed reference a trained BeT
    goal_rule: random_episode   # goals from anywhere in the same drive: a route goal is passed and must still hold
    temperature: 0.05           # steady steering: held out 0.53 at 1.0 (the authors'), 0.68 at 0.3, 0.79 at 0.05 (docs/results.md)
    optimization:
      epochs: 20
      batch_size: 64
      lr: 0.001
      lr_schedule: cosine
      warmup_steps: 500
      weight_decay: 0.1
      betas: [0.9, 0.95]
      grad_clip: 1.0
      seed: 0
      num_threads: 2
      validation_batches: 50
      device: auto
      precision: auto
    registered_model_name: cbet-fork
    distributed:
      nproc_per_node: 1

# The state reference on the visual kitchen's play (its 30-D observation, which the camera
# policy never sees), and the recipe train_visual starts from (parameters_train_visual.yml).
kitchen_visual:
  train:
    model:
      conditioning: goal
      window: 10                # T, current frames (paper)
      goal_length: 10           # G, future conditional frames (paper)
      n_layer: 4
      n_head: 4
      n_embd: 96
      dropout: 0.1
      focal_gamma: 2.0
      offset_loss_scale: 1000.0 # the paper's kitchen scale
      obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]   # the env's noisy observation: robot qpos 9 + objects 21
      goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
    goal_rule: random_future    # goals relabelled from the same episode's future
    temperature: 0.5            # bin sampling at eval; 1.0 (the authors) -> 0.5: held out 2.53 -> 3.01 (docs/results.md)
    optimization:
      epochs: 12
      batch_size: 64
      lr: 0.001
      lr_schedule: cosine
      warmup_steps: 1000
      weight_decay: 0.1
      betas: [0.9, 0.95]
      grad_clip: 1.0
      seed: 0
      num_threads: 2
      validation_batches: 50
    registered_model_name: cbet-kitchen-visual-state
    distributed:
      nproc_per_node: 1
