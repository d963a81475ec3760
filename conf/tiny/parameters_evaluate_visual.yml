blockpush:
  evaluate_visual:
    num_goals: 2
    rollouts_per_goal: 1
    max_steps: 20
    videos: 1
    camera_size: 48
fork:
  evaluate_visual:
    num_goals: 3
    rollouts_per_goal: 1
    max_steps: 20
    videos: 1
    camera_size: 48

kitchen_visual:
  evaluate_visual:
    num_goals: 1
    rollouts_per_goal: 1
    max_steps: 10
    stop_at_goal: true
    outcome_videos: true
    videos: 1
    camera_size: 48
