# The visual policy on the same goal sets as `evaluate` (same seed, same episodes): both
# cameras rendered and encoded at every step, goals the encoded final frames.
blockpush:
  evaluate_visual:
    num_goals: 50
    rollouts_per_goal: 2
    max_steps: 300
    workers: 2
    videos: 4
    camera_size: 96            # must be the recorded frame size the encoders were trained on
    seed: 0
    unconditional_reference: true

fork:
  evaluate_visual:
    num_goals: 60
    rollouts_per_goal: 2
    max_steps: 350
    workers: 2
    videos: 4
    camera_size: 96            # the recorded frame size the encoders were trained on
    seed: 0
    train_reference: false     # the training-goal run would add 5 of the chain's 30 minutes
    unconditional_reference: true
    unconditional_rollouts_per_goal: 1   # the goal-removed reference once per goal: 60 rollouts, 1.5 of the chain's minutes saved

# The paper's protocol (Tables 4 and 5): goals of the seven kinds of envs/kitchen/protocol.py in
# turn, 16 goals x 5 rollouts = knobs 20 trials, the oven door, the microwave, the pot and each
# long-horizon pair 10; every rollout from the neutral pose. The paper conditions on its play
# (the training goals here: train_reference); the held-out goals are sequences never trained on.
kitchen_visual:
  evaluate_visual:
    num_goals: 16
    rollouts_per_goal: 5
    max_steps: 300             # a conditional is one or two tasks: about 100-220 steps of play
    stop_at_goal: true         # a rollout ends once its goal's tasks are done: the same score, fewer frames
    outcome_videos: true       # one success and one failure per conditional, from the frames the policy saw
    workers: 2
    videos: 2
    camera_size: 96            # the recorded frame size the encoders were trained on
    seed: 0
    train_reference: true
    unconditional_reference: true
    unconditional_rollouts_per_goal: 1
