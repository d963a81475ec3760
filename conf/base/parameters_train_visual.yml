# C-BeT on the encode stage's camera features: the state-based model's trunk and training
# recipe, on 2048-D observations (2 x 512 embeddings + 1024 proprio), conditioned on the
# encoded final frames of the same episode (the paper's goal images).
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
      conditioning: goal
      window: 5
      goal_length: 3
      n_layer: 4
      n_head: 4
      n_embd: 72
      dropout: 0.1
      focal_gamma: 2.0
      offset_loss_scale: 100000.0
      obs_keep: null            # every feature; images carry no privileged target coordinates to hide
      goal_keep: null
      # Gaussian noise (normalised units) on the inputs while training. It narrows the gap
      # between training and validation class loss (0.63 / 1.13 at 0.5 after 40 epochs, against
      # 0.08 / 2.12 without after 80) but the 20-goal scores fell (0.125 at 0.5, 0.06 at 1.5).
      input_noise: 0.0
    goal_rule: episode_end
    temperature: 1.0
    optimization:
      epochs: 80                # about 13 minutes on 2 cores, inside the visual chain's 45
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
    registered_model_name: cbet-blockpush-visual
