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
