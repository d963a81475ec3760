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
    # steering is a mirror image between the routes: fit the bins to the actions and their
    # left-right mirror, so both turns get bins alike (state-based held out 0.892 -> 0.967, the
    # left branch 0.719 -> 1.000; camera 0.658 / 0.633 -> 0.725 / 0.625 for seeds 0 / 1, but its route
    # follows the goal less often, 79 / 72 -> 67 / 54 of 80; docs/results.md)
    mirror_dims: [1]

kitchen_visual:
  bins:
    k: 64
    seed: 0
    n_init: 4
