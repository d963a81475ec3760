# A few episodes, for tests and smoke runs: `KEDRO_ENV=tiny dvc repro` or `kedro run --env tiny`.
blockpush:
  collect:
    num_episodes: 6
    camera_size: 48
kitchen:
  collect:
    num_episodes: 4
    max_steps: 500
    num_plans: 3
    heldout_combinations: 1
    heldout_episode_fraction: 0.25  # with these seeds: episode 3 plays the held-out combination
    executed_action_noise: 0.0  # plain play: four episodes must still give goals
fork:
  collect:
    num_episodes: 6
    camera_size: 48

kitchen_visual:
  collect:
    num_episodes: 4
    max_steps: 300
    plan_lengths: [1]           # one task each: about 100 steps
    plan_length_weights: null
    num_plans: 5
    heldout_plans: [[microwave], [hinge cabinet]]
    heldout_episode_fraction: 0.25  # with these seeds: episode 3 plays a held-out plan (the microwave)
    camera_size: 48
    executed_action_noise: 0.0
