# Paper scale (C-BeT section 4.2): 1000 play episodes.
blockpush:
  collect:
    num_episodes: 1000

# The paper's CARLA frames are 224 x 224.
fork:
  collect:
    camera_size: 224

# The paper's kitchen cameras (section 5): 224 x 224 frames, as its ResNet-18s take them.
kitchen_visual:
  collect:
    camera_size: 224
