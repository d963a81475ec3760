# k-means action bins on the training split's actions (BeT); K = 24 for block push (paper table).
blockpush:
  bins:
    k: 24
    seed: 0
    n_init: 4

# K = 64 for the kitchen (paper table).
kitchen:
  bins:
    k: 64
    seed: 0
    n_init: 4

# [acceleration, steering]: K = 32
fork:
  bins:
    k: 32
    seed: 0
    n_init: 4
