blockpush:
  encode:
    proprio_repeat: 4
    embed_batch_size: 64
    max_frames: 64
    byol:
      projector_hidden: 64
      predictor_hidden: 64
      projection_dim: 32
    training:
      steps: 3
      batch_size: 8
      log_every: 1
    diagnostic:
      queries: 50
      database: 200
      keypoint_steps: 20
fork:
  encode:
    embed_batch_size: 64
    max_frames: 64
    byol:
      projector_hidden: 64
      predictor_hidden: 64
      projection_dim: 32
    training:
      steps: 3
      batch_size: 8
      log_every: 1
    diagnostic:
      queries: 50
      database: 200

kitchen_visual:
  encode:
    embed_batch_size: 64
    max_frames: 64
    byol:
      projector_hidden: 64
      predictor_hidden: 64
      projection_dim: 32
    training:
      steps: 2
      batch_size: 8
      log_every: 1
    diagnostic:
      queries: 50
      database: 200
