kitchen:
  bins:
    k: 16
    n_init: 1
fork:
  bins:
    k: 8
    n_init: 1

kitchen_visual:
  bins:
    k: 8
    n_init: 1
