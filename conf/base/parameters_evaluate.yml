# Goal-conditioned rollouts in the simulator. Two goal sets, both reported: the final frames
# of held-out (validation) episodes and of training episodes; each rollout starts from its
# goal episode's layout (same seed).
blockpush:
  evaluate:
    num_goals: 50              # per goal set (fewer if the split has fewer solved episodes)
    rollouts_per_goal: 2
    max_steps: 300             # the authors' evaluation cap
    workers: 2                 # simulator processes; the policy runs batched in the main one
    videos: 4                  # rollouts filmed per run, goal drawn in
    camera_size: 96
    seed: 0
    num_threads: 2             # torch threads of the batched policy; fixed so a rerun repeats bit for bit
    unconditional_reference: true   # the same model with the goal removed, for reference
    outcome_goals: true        # the held-out goals again, asked by block positions alone (each block at its target's centre)

# The authors' kitchen protocol: 20 goals x 5 rollouts, the goal = the last 10 observations of
# an episode that completed its 4 tasks; every rollout starts from the env's fixed reset.
kitchen:
  evaluate:
    num_goals: 20
    rollouts_per_goal: 5
    max_steps: 600             # the scripted play takes about 410 steps for 4 tasks (the authors: 300)
    workers: 2
    videos: 2
    camera_size: 128
    seed: 0
    num_threads: 2
    unconditional_reference: true
    # Goals by outcome: the held-out goals asked by their tasks alone (the objects at the tasks'
    # goals, the arm at its start pose), and each of the 35 four-task combinations, with and
    # without the goal; a table per combination in evaluation_mode_confusion.md.
    outcome_goals: true
    playable_rollouts_per_goal: 2

# The authors' CARLA protocol: goals of two kinds in turn, a frame on one route (twice) and
# the shared goal area (once), from held-out and training drives; every rollout starts where
# its goal's drive started.
fork:
  evaluate:
    num_goals: 60              # per goal set: 40 route frames + 20 goal areas
    rollouts_per_goal: 2
    max_steps: 350
    workers: 2
    videos: 4
    camera_size: 96
    seed: 0
    num_threads: 2
    unconditional_reference: true

kitchen_visual:
  evaluate:
    num_goals: 20
    rollouts_per_goal: 5
    max_steps: 600             # the scripted play takes about 410 steps for 4 tasks (the authors: 300)
    workers: 2
    videos: 2
    camera_size: 128
    seed: 0
    num_threads: 2
    unconditional_reference: true
