# Paper scale (C-BeT section 4.2): 1000 play episodes.
blockpush:
  collect:
    num_episodes: 1000

# The paper's CARLA frames are 224 x 224.
fork:
  collect:
    camera_size: 224
