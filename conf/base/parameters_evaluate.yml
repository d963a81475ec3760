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
