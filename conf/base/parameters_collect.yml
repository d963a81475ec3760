# Scripted play on block push. Sized so the main job runs in minutes on a laptop;
# `kedro run --env paper` collects the paper's 1000 episodes.
blockpush:
  collect:
    num_episodes: 500
    seed: 0
    workers: 2            # processes; each has its own simulator and EGL renderer
    camera_size: 96       # square images, pixels
    cameras: [overhead, front]
    max_steps: 300
    video_crf: 0          # 0 = lossless H.264 (RGB); >0 trades exactness for size
    agent:
      max_speed: 0.025            # m per step while travelling
      push_speed: 0.018           # m per step while pushing
      action_noise_std: 0.002
      hesitation_prob: 0.015      # per step
      hesitation_steps: [2, 6]
      whim_reapproach_prob: 0.006 # per pushing step
      give_up_prob: 0.03          # per push: abandoned attempts stay in the data
      placed_tolerance: 0.02
      max_push_steps: 120

# Scripted seven-task play in gymnasium-robotics' FrankaKitchen-v1: each episode carries out
# one plan (four distinct tasks in an order). State-only by default (cameras render at about
# 25 steps/s on a CPU).
kitchen:
  collect:
    num_episodes: 400
    seed: 0
    workers: 2
    max_steps: 700              # an episode ends when its plan is over (about 410 steps), or here
    num_plans: 300              # orders of 4 tasks the training split is played from (24 -> 300: selectivity 0.07 -> 0.28)
    heldout_combinations: 3     # 4-task combinations recorded only into validation (one plan each)
    heldout_episode_fraction: 0.11  # episodes that play a held-out combination (~44 of 400)
    cameras: []                 # [front_left, front_right] to record the kitchen from two cameras
    camera_size: 96
    video_crf: 0
    executed_action_noise: 0.1  # DART: std of noise added to the executed action (the agent's own is recorded); 0.63 -> 2.49 held out
    robot_noise_ratio: 0.01     # the env's observation noise (its defaults)
    object_noise_ratio: 0.0005
    agent:
      jitter: 0.008             # m of uniform waypoint jitter per axis
      speed_range: [0.7, 1.0]   # of the controller's speeds, drawn per episode
      hesitation_prob: 0.01     # per step
      hesitation_steps: [2, 6]
      retries: 1                # further attempts at a failed task
      give_up_prob: 0.03        # per task: abandoned attempts stay in the data
      reach_tolerance: 0.012
      waypoint_steps: 45

# Scripted driving on the fork road (highway-env): each episode drives one route, chosen at
# random, from the start to the shared goal area; 200 episodes, the paper's CARLA size.
fork:
  collect:
    num_episodes: 200
    seed: 0
    workers: 2
    camera_size: 96       # the ego-centred top-down camera (conf/paper: 224, the paper's size)
    cameras: [topdown]
    max_steps: 350        # an episode reaches the goal area in about 220 steps
    video_crf: 0
    agent:
      speed_range: [9.0, 13.0]    # m/s, each episode's mean target speed
      speed_drift_std: 1.0        # m/s
      lateral_offset_std: 0.5     # m from the lane centre, drifting
      lateral_offset_limit: 1.0
      drift_time: 3.0             # s
      action_noise_std: 0.03
      approach_offset: 0.0        # m towards the exit's side before the fork: 0, so that only the goal tells the
                                  # route (at 1.2 m a 1 s window read the route off the car's own drift, docs/results.md)

# The paper's real-robot play (section 5) in this kitchen: sequences of one to four of its
# tasks (the knobs: either burner; the oven door: the hinge cabinet; the microwave door; the
# pot: the kettle), each from the robot's neutral pose, filmed from the front left and the
# front right. The paper: 460 sequences, 45,287 frames; the 190 or so training sequences of
# these 240 are about 42,000.
kitchen_visual:
  collect:
    num_episodes: 240
    seed: 0
    workers: 2
    max_steps: 700
    tasks: [bottom burner, top burner, hinge cabinet, microwave, kettle]
    plan_lengths: [1, 2, 3, 4]
    # The paper's conditionals are one task (Table 4) and two in an order (Table 5) from its
    # play: with these weights each task alone is about 11 of the 190 training sequences and
    # each ordered pair about 4 (there are 20 such pairs against 5 single tasks).
    plan_length_weights: [0.3, 0.4, 0.2, 0.1]
    num_plans: 205              # every order of 1-4 of the 5 tasks
    heldout_combinations: 0
    # Fresh sequences of the paper's conditionals, recorded only into the validation split: the
    # unseen conditionings (its "fresh demonstrations"), about 6 of each among 240 sequences.
    heldout_plans:
      - [bottom burner]
      - [top burner]
      - [hinge cabinet]
      - [microwave]
      - [kettle]
      - [hinge cabinet, kettle]
      - [microwave, hinge cabinet]
      - [kettle, microwave]
    heldout_episode_fraction: 0.2
    cameras: [front_left, front_right]
    camera_size: 96             # conf/paper: 224
    video_crf: 0
    executed_action_noise: 0.1
    robot_noise_ratio: 0.01
    object_noise_ratio: 0.0005
    agent:
      jitter: 0.008
      speed_range: [0.7, 1.0]
      hesitation_prob: 0.01
      hesitation_steps: [2, 6]
      retries: 1
      give_up_prob: 0.03
      reach_tolerance: 0.012
      waypoint_steps: 45
