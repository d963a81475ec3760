blockpush:
  compare:
    common:
      seeds: [0]        # one seed: the averaging over seeds is the in-process compare test's (tests/pipelines/compare)
      parallel_seeds: 1
      num_goals: 2
      evaluate:
        rollouts_per_goal: 1
        max_steps: 10
        videos: 1
        camera_size: 48
      optimization:
        epochs: 1
        validation_batches: 2
    methods:
      wgcsl:
        model:
          hidden: 32
        optimization:
          epochs: 1
      gofar:
        model:
          hidden: 32
        optimization:
          epochs: 1
      cibc:                 # a tiny energy and optimiser: the chain's wiring, not its scores
        model:
          width: 32
          depth: 2
          counter_examples: 16
          inference_samples: 64
        optimization:
          epochs: 1
      gti:                  # a tiny goal network and trunk: the chain's wiring, not its scores
        model:
          vae_hidden: 32
          n_layer: 1
          n_head: 2
          n_embd: 16
        optimization:
          epochs: 1
      ril:                  # tiny MLPs and windows: the chain's wiring, not its scores
        model:
          window: 4
          high_horizon: 8
          replan_every: 3
          hidden: 32
        optimization:
          epochs: 1
      play_lmp:             # a tiny plan space, GRUs and window: the chain's wiring, not its scores
        model:
          window: 3
          latent_dim: 4
          hidden: 16
        optimization:
          epochs: 1
kitchen:
  compare:
    common:
      seeds: [0]
      parallel_seeds: 1
      num_goals: 1
      evaluate:
        rollouts_per_goal: 1
        max_steps: 10
        videos: 0
        camera_size: 48
      optimization:
        epochs: 1
        validation_batches: 2
    methods:
      gcbc:
        optimization:
          epochs: 1
      wgcsl:
        model:
          hidden: 32
        optimization:
          epochs: 1
      gofar:
        model:
          hidden: 32
        optimization:
          epochs: 1
      cibc:                 # a tiny energy and optimiser: the chain's wiring, not its scores
        model:
          width: 32
          depth: 2
          counter_examples: 16
          inference_samples: 64
        optimization:
          epochs: 1
      gti:                  # a tiny goal network and trunk: the chain's wiring, not its scores
        model:
          vae_hidden: 32
          n_layer: 1
          n_head: 2
          n_embd: 16
        optimization:
          epochs: 1
      ril:                  # tiny MLPs and windows: the chain's wiring, not its scores
        model:
          window: 4
          high_horizon: 8
          replan_every: 3
          hidden: 32
        optimization:
          epochs: 1
      play_lmp:             # a tiny plan space, GRUs and window: the chain's wiring, not its scores
        model:
          window: 3
          latent_dim: 4
          hidden: 16
        optimization:
          epochs: 1
fork:
  compare:
    common:
      seeds: [0]
      parallel_seeds: 1
      num_goals: 3
      evaluate:
        rollouts_per_goal: 1
        max_steps: 10
        videos: 0
        camera_size: 48
      optimization:
        epochs: 1
        validation_batches: 2
    methods:
      gcbc:
        optimization:
          epochs: 1
      wgcsl:
        model:
          hidden: 32
        optimization:
          epochs: 1
      gofar:
        model:
          hidden: 32
        optimization:
          epochs: 1
      cibc:                 # a tiny energy and optimiser: the chain's wiring, not its scores
        model:
          width: 32
          depth: 2
          counter_examples: 16
          inference_samples: 64
        optimization:
          epochs: 1
      gti:                  # a tiny goal network and trunk: the chain's wiring, not its scores
        model:
          vae_hidden: 32
          n_layer: 1
          n_head: 2
          n_embd: 16
        optimization:
          epochs: 1
      ril:                  # tiny MLPs and windows: the chain's wiring, not its scores
        model:
          window: 4
          high_horizon: 8
          replan_every: 3
          hidden: 32
        optimization:
          epochs: 1
      play_lmp:             # a tiny plan space, GRUs and window: the chain's wiring, not its scores
        model:
          window: 3
          latent_dim: 4
          hidden: 16
        optimization:
          epochs: 1

kitchen_visual:
  compare:
    common:
      seeds: [0]
      parallel_seeds: 1
      num_goals: 1
      evaluate:
        rollouts_per_goal: 1
        max_steps: 10
        videos: 0
        camera_size: 48
      optimization:
        epochs: 1
        validation_batches: 2
    methods:
      gcbc:
        optimization:
          epochs: 1
      wgcsl:
        model:
          hidden: 32
        optimization:
          epochs: 1
      gofar:
        model:
          hidden: 32
        optimization:
          epochs: 1
      cibc:                 # a tiny energy and optimiser: the chain's wiring, not its scores
        model:
          width: 32
          depth: 2
          counter_examples: 16
          inference_samples: 64
        optimization:
          epochs: 1
      gti:                  # a tiny goal network and trunk: the chain's wiring, not its scores
        model:
          vae_hidden: 32
          n_layer: 1
          n_head: 2
          n_embd: 16
        optimization:
          epochs: 1
      ril:                  # tiny MLPs and windows: the chain's wiring, not its scores
        model:
          window: 4
          high_horizon: 8
          replan_every: 3
          hidden: 32
        optimization:
          epochs: 1
      play_lmp:             # a tiny plan space, GRUs and window: the chain's wiring, not its scores
        model:
          window: 3
          latent_dim: 4
          hidden: 16
        optimization:
          epochs: 1
