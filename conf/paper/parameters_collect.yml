# Paper scale (C-BeT section 4.2): 1000 play episodes.
blockpush:
  collect:
    num_episodes: 1000
