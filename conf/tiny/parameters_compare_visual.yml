fork:
  compare_visual:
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
blockpush:
  compare_visual:
    common:
      seeds: [0]
      parallel_seeds: 1
      num_goals: 2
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
  compare_visual:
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
