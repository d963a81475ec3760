# The visual observation of the paper's real-robot setup (section 5.1), on block push's two
# cameras: one BYOL-fine-tuned ResNet-18 per camera (512 numbers each) + (sin, cos) of the
# proprio part repeated R times. Sized so that encode + train_visual + evaluate_visual
# finish within 45 minutes on 2 CPU cores; `--env paper` has the paper-scale setting.
blockpush:
  encode:
    cameras: null               # null: the dataset's cameras (block push: overhead, front)
    proprio_indices: null       # null: the dataset's proprioception (block push: the effector's x, y)
    proprio_encoding: null      # null: the dataset's (block push: angle, i.e. (sin, cos))
    proprio_repeat: 256         # 2 x 2 x 256 = 1024 numbers, as much as the two embeddings (paper: 1036)
    embed_batch_size: 256
    # The ResNet stage whose spatial map is stored per frame for the policy's keypoint heads:
    # layer4, 512 x 3 x 3 at 96 px (float16, about 0.5 GB per camera for the main job's data).
    # A keypoint read-out places the blocks to 3.5 mm from it (layer3 4.0, layer2 3.5 at 4x the
    # size; pooled embedding 7.8): `python -m studies.spatial_readout`. null: none.
    map_stage: layer4
    max_frames: 20000           # training frames per camera that BYOL samples from (consecutive frames are near duplicates)
    weights_path: null          # a local torchvision ResNet-18 ImageNet state dict, if you have one; nothing is downloaded
    byol:
      projector_hidden: 1024    # BYOL: 4096; 1024 is plenty for 96x96 frames on a CPU
      projection_dim: 256
      predictor_hidden: 1024
      base_momentum: 0.99
      # Augmentations: BYOL's, made milder where they would erase what the task is about
      # (paper section 5.4): the blocks differ only by colour and the mode by positions, so
      # no grayscale, no flips, little hue and crops that keep most of the table in view.
      crop_scale: [0.6, 1.0]
      hflip_prob: 0.0
      color_jitter: [0.4, 0.4, 0.2, 0.02]   # brightness, contrast, saturation, hue
      color_jitter_prob: 0.8
      grayscale_prob: 0.0
      blur_prob: 0.5
      blur_kernel: 9
      blur_sigma: [0.1, 2.0]
      # "byol": the augmentations above. "shift": position-preserving, for manipulation frames:
      # a random shift of up to shift_pixels (edge padding, crop back) and mild brightness and
      # contrast; no scale change, blur, flip or grayscale (the settings above are then unused).
      augmentation: shift
      shift_pixels: 4
      shift_brightness_contrast: [0.2, 0.2]
      precision: auto           # bfloat16 autocast on CPUs with AMX / AVX512-BF16 (30x slower elsewhere), else float32
    training:
      steps: 300                # per camera: about 5 minutes on 2 cores
      batch_size: 64
      lr: 0.0003
      weight_decay: 0.000001
      seed: 0
      num_threads: 2
      log_every: 10
    diagnostic:
      queries: 1000             # held-out frames
      database: 20000           # training frames searched for their neighbours
      neighbours: 5
      position_tolerance: 0.05  # metres, for each block
      seed: 0
      keypoint_steps: 3000      # the keypoint read-out of each camera's feature map (about 15 s per camera)
      keypoints: 32

# The fork road's one camera, ego-centred and top-down. What the policy needs from it is
# coarse (which branch's markers are around, where the road runs), so BYOL's own
# augmentations are kept except those that would erase it: no flips (left and right are the
# routes), no grayscale and little hue (the branches differ by colour).
fork:
  encode:
    cameras: null               # the dataset's: topdown
    proprio_indices: []         # camera only, as the paper's CARLA policy: the speed beside it ([3]) did worse (docs/results.md)
    proprio_encoding: linear    # a speed is read as it is, not as (sin, cos)
    proprio_repeat: 32          # with proprio_indices [3]: 32 numbers beside the camera's 512
    embed_batch_size: 256
    map_stage: null             # the pooled embeddings are the observation
    max_frames: 20000
    weights_path: null
    byol:
      projector_hidden: 1024
      projection_dim: 256
      predictor_hidden: 1024
      base_momentum: 0.99
      crop_scale: [0.6, 1.0]
      hflip_prob: 0.0
      color_jitter: [0.4, 0.4, 0.2, 0.02]
      color_jitter_prob: 0.8
      grayscale_prob: 0.0
      blur_prob: 0.5
      blur_kernel: 9
      blur_sigma: [0.1, 2.0]
      augmentation: shift
      shift_pixels: 4
      shift_brightness_contrast: [0.2, 0.2]
      precision: auto
    training:
      steps: 200                # 9.7 min at 2.9 s a step on 2 cores; the chain has 30 minutes
      batch_size: 64
      lr: 0.0003
      weight_decay: 0.000001
      seed: 0
      num_threads: 2
      log_every: 10
    diagnostic:
      queries: 1000
      database: 20000
      neighbours: 5
      position_tolerance: 2.0   # metres, for the car's x and y
      seed: 0
      keypoint_steps: 0
      keypoints: 32

# The paper's real-robot observation (section 5.1): a BYOL-fine-tuned ResNet-18 per camera
# (front left, front right: 512 numbers each) + the arm's seven joint angles as (sin, cos),
# repeated 74 times (7 x 2 x 74 = 1036, the paper's), 2060 numbers in all. What the policy must
# see is coarse (which door is open, whether the kettle moved), as on the fork road.
kitchen_visual:
  encode:
    cameras: null               # the dataset's: front_left, front_right
    proprio_indices: null       # the dataset's: the arm's seven joints
    proprio_encoding: null      # the dataset's: angle, (sin, cos)
    proprio_repeat: 74          # the paper's
    embed_batch_size: 256
    map_stage: null             # the pooled embeddings are the observation, as the paper's
    max_frames: 20000
    weights_path: null
    byol:
      projector_hidden: 1024
      projection_dim: 256
      predictor_hidden: 1024
      base_momentum: 0.99
      crop_scale: [0.6, 1.0]
      hflip_prob: 0.0           # left and right are different doors
      color_jitter: [0.4, 0.4, 0.2, 0.02]
      color_jitter_prob: 0.8
      grayscale_prob: 0.0
      blur_prob: 0.5
      blur_kernel: 9
      blur_sigma: [0.1, 2.0]
      augmentation: shift
      shift_pixels: 4
      shift_brightness_contrast: [0.2, 0.2]
      precision: auto
    training:
      steps: 100                # per camera: about 5 minutes each on 2 cores (fork: 2.9 s a step)
      batch_size: 64
      lr: 0.0003
      weight_decay: 0.000001
      seed: 0
      num_threads: 2
      log_every: 10
    diagnostic:
      queries: 1000
      database: 20000
      neighbours: 5
      position_tolerance: 0.1   # per task joint (rad, the kettle's m): the same door, knob or kettle state
      seed: 0
      keypoint_steps: 0
      keypoints: 32
