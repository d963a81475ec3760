# Paper scale for the encoders: BYOL's own projector sizes and many more steps over every
# training frame. Hours on 2 CPU cores; meant for a bigger machine (or a GPU).
blockpush:
  encode:
    max_frames: 1000000
    byol:
      projector_hidden: 4096
      predictor_hidden: 4096
    training:
      steps: 20000
      batch_size: 256
      log_every: 100

fork:
  encode:
    max_frames: 1000000
    byol:
      projector_hidden: 4096
      predictor_hidden: 4096
    training:
      steps: 20000
      batch_size: 256
      log_every: 100
