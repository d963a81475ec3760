# Paper scale (C-BeT section 4.2): 1000 play episodes.
collect:
  num_episodes: 1000
