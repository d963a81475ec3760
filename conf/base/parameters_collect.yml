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
