# C-BeT on the encode stage's camera features: the train recipe (parameters_train.yml) with
# the overrides below, on 2048-D observations (2 x 512 embeddings + 1024 proprio), conditioned
# on the encoded final frames of the same episode (the paper's goal images). Recipe keys
# (architecture, model, optimization, goal_rule, temperature) override the train recipe's;
# the other keys are the visual chain's own.
blockpush:
  train_visual:
    # cbet: C-BeT on the pooled embeddings (held-out 0.225 with the shift-preset encoders).
    # keypoint_cbet: per camera, a spatial-softmax keypoint head (1x1 conv to K keypoints,
    # learnable temperature, expected x and y) reads the encode stage's feature map, trained
    # jointly with C-BeT, goal frames through the same heads (0.165 so far; set
    # proprio_repeat: 32, and model.keypoints / head_precision apply). docs/visual-ablation.md.
    architecture: cbet
    proprio_repeat: null        # keypoint_cbet: 32, i.e. 128 proprio numbers beside 2 cameras x 32 keypoints x 2
    head_pretraining_steps: 0   # keypoint_cbet: pretrain the heads as spatial autoencoders of the frames first
    model:
      obs_keep: null            # every feature; images carry no privileged target coordinates to hide
      goal_keep: null
      input_noise: 0.0
    optimization:
      epochs: 80                # about 13 minutes on 2 cores, inside the visual chain's 45
      lr: 0.001                 # the visual chain's figures were made at these two; the main job
      num_threads: 2            # trains 35 epochs on one thread (docs/performance.md)
    registered_model_name: cbet-blockpush-visual

# C-BeT on the fork road's BYOL embeddings (512-D per frame), goals the encoded frames of a
# future window of the same drive.
fork:
  train_visual:
    architecture: cbet
    proprio_repeat: null
    head_pretraining_steps: 0
    model:
      obs_keep: null
      goal_keep: null
      input_noise: 0.0
      goal_dropout: 0.0         # from the camera the route follows the goal at 0 (1 wrong in 80 route rollouts), not at the train recipe's 0.1 (10 of 48 right goals went left)
      window: 10                # 1 s of frames, the paper's: the camera shows speed only as frame-to-frame motion
      goal_length: 10           # (held out 0.817 against 0.658 at 5 / 3, on drives without the approach offset)
    optimization:
      epochs: 12                # the validation loss is lowest at epochs 3-6 of 20 and climbs after: training seeds 0 / 1 held out 0.950 / 0.858 at 20 epochs, 0.975 / 0.925 at 12, 0.875 / 0.958 at 8 (docs/results.md)
    temperature: 0.2            # the train recipe's 0.05 is near greedy, and a throttle set blind drifts (comparison seeds 0 / 1 / 2 held out 0.992 / 0.850 / 0.833 at 0.05, 0.983 / 0.950 / 0.883 at 0.3); training seeds 0 / 1 route goals 0.938 / 0.963 at 0.3, 0.963 / 0.963 at 0.2 (docs/results.md)
    registered_model_name: cbet-fork-visual

# C-BeT on the visual kitchen's observation (two embeddings + the arm's angles), the paper's
# real-robot policy: the kitchen recipe (parameters_train.yml) with the paper's window and
# goal of 10 frames each.
kitchen_visual:
  train_visual:
    architecture: cbet
    proprio_repeat: null        # encode's (74)
    head_pretraining_steps: 0
    model:
      obs_keep: null
      goal_keep: null
      input_noise: 0.0
      goal_dropout: 0.0
      window: 10
      goal_length: 10
    optimization:
      epochs: 10                # about 42,000 training steps of play
    temperature: 0.5
    registered_model_name: cbet-kitchen-visual
