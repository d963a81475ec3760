kitchen:
  bins:
    k: 16
    n_init: 1
