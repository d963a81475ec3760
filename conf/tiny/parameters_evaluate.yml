blockpush:
  evaluate:
    num_goals: 2
    rollouts_per_goal: 1
    max_steps: 20
    videos: 1
    camera_size: 48
    outcome_goals: true
kitchen:
  evaluate:
    num_goals: 1
    rollouts_per_goal: 2
    max_steps: 20
    videos: 1
    camera_size: 48
    outcome_goals: true
    playable_rollouts_per_goal: 1
fork:
  evaluate:
    num_goals: 3
    rollouts_per_goal: 1
    max_steps: 20
    videos: 1
    camera_size: 48

kitchen_visual:
  evaluate:
    num_goals: 1
    rollouts_per_goal: 1
    max_steps: 10
    videos: 1
    camera_size: 48
