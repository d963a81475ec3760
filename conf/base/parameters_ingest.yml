blockpush:
  ingest:
    validation_fraction: 0.15    # deterministic, by a hash of the episode name; 500 episodes -> ~75 held out
    split_seed: 0
    skip_bad_episodes: false     # true: leave bad episodes out and report them
    required_cameras: null       # null: every camera of the dataset description; [] requires none
    workers: 2
    allowed_roots: []            # extra folders the raw dataset's symlinks may point into; the dataset
                                 # and its DVC cache (.dvc/cache) are always allowed, anything else refused

kitchen:
  ingest:
    validation_fraction: 0.1     # by name hash, beside the held-out combinations the recorder pins to validation
    split_seed: 0
    skip_bad_episodes: false
    required_cameras: null
    workers: 2
    allowed_roots: []

fork:
  ingest:
    validation_fraction: 0.25    # 200 episodes -> ~50 held out, each a route goal and a goal-area goal
    split_seed: 0
    skip_bad_episodes: false
    required_cameras: null
    workers: 2
    allowed_roots: []

kitchen_visual:
  ingest:
    validation_fraction: 0.0    # the validation split is the collect stage's held-out plans, fresh sequences
    split_seed: 0
    skip_bad_episodes: false
    required_cameras: null      # the dataset's: front_left, front_right
    workers: 2
    allowed_roots: []
