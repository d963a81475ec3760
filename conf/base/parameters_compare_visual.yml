# The comparison on camera features (the paper's CARLA row, Table 3): every method x seed
# trained on the encode stage's embeddings of the same frames, evaluated as visual policies
# (frames rendered live and encoded) on the same goal sets. Every method is the visual recipe
# (parameters_train.yml with parameters_train_visual.yml's overrides) with `common.optimization`
# and the method's own keys; each override has its reason beside it, none is tuned against the
# evaluation. `dvc repro compare_visual_summary@fork`.
fork:
  compare_visual:
    common:
      seeds: [0, 1, 2, 3, 4]    # 5, not 3: the t-interval's half-width is 2.48 seed deviations at 3 seeds, 1.24 at 5
      parallel_seeds: 3         # seeds trained at once, one thread each (seeds already run with these settings are reused)
      goal_length: 10           # the visual recipe's (parameters_train_visual.yml)
      num_goals: 60             # per goal set, as `evaluate_visual`: 40 route frames + 20 goal areas
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 2
        max_steps: 350
        workers: 2
        videos: 1
        camera_size: 96         # the recorded frame size the encoders were trained on
        train_reference: false  # held-out goals only, as evaluate_visual: the training goals doubled each method's rollouts (11-12 min of 3 seeds)
      optimization:
        epochs: 12              # the visual recipe's (parameters_train_visual.yml)
        validation_batches: 20
    methods:
      cbet:
        paper_score: 0.98       # Table 3, CARLA (shown beside, never used)
        temperature: 0.3        # each method's 5 seeds ran at 0.3, the visual recipe's value then (train_visual now samples at 0.2)
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: 0.62
        temperature: 0.3
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: 0.31
        temperature: 0.3
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: 0.04
        temperature: 0.3
        # Lynch et al.'s MLP on [observation, future goal], here the 512-D embeddings of the
        # current and of one future frame; actions in [-1, 1], so the MSE is scaled like C-BeT's
        # offsets (100).
        description: "GCBC: MLP on [observation, future goal], MSE"
        architecture: gcbc
        goal_rule: random_future
        model:
          window: 1
          goal_length: 1
          hidden: 256
          n_layer: 3
          dropout: 0.1
          action_loss_scale: 100.0
          obs_keep: null
          goal_keep: null
        optimization:
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: 1.0        # the paper's one-hot route labels
        temperature: 0.3
        description: "C-BeT conditioned on the route driven (one-hot) instead of goal frames"
        model:
          conditioning: label
          label_dim: 2

# Block push's two cameras, the same five methods (`kedro run --pipelines compare_visual
# --namespaces blockpush`; not a DVC stage: hours on 2 cores, and the visual policy is at
# 0.2-0.3 there, docs/visual-ablation.md).
blockpush:
  compare_visual:
    common:
      seeds: [0, 1, 2]
      parallel_seeds: 3
      goal_length: 3
      num_goals: 50
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 2
        max_steps: 300
        workers: 2
        videos: 1
        camera_size: 96
      optimization:
        epochs: 35
        validation_batches: 20
    methods:
      cbet:
        paper_score: 0.90
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: 0.35
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: 0.34
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: 0.06
        description: "GCBC: MLP on [observation, future goal], MSE"
        architecture: gcbc
        goal_rule: random_future
        model:
          window: 1
          goal_length: 1
          hidden: 256
          n_layer: 3
          dropout: 0.1
          action_loss_scale: 100000.0
          obs_keep: null
          goal_keep: null
        optimization:
          epochs: 100
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: 0.89
        description: "C-BeT conditioned on one-hot mode labels instead of goals"
        model:
          conditioning: label
          label_dim: 4

# The paper's Table 4 and 5 methods on the visual kitchen's camera observation.
kitchen_visual:
  compare_visual:
    common:
      seeds: [0, 1]             # the issue's 2
      parallel_seeds: 2
      goal_length: 10           # the visual recipe's (parameters_train_visual.yml)
      num_goals: 16             # evaluate_visual's: the paper's trials per conditional at 5 rollouts per goal
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 5
        max_steps: 300
        stop_at_goal: true
        workers: 2
        videos: 1
        camera_size: 96         # the recorded frame size the encoders were trained on
        train_reference: false  # the unseen conditionings only (fresh held-out sequences): the training goals would double
                                # each seed's rollouts; evaluate_visual reports them for the main policy
      optimization:
        epochs: 10              # the visual recipe's (parameters_train_visual.yml)
        validation_batches: 20
    methods:
      cbet:
        paper_score: null
        temperature: 0.5
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: null
        temperature: 0.5
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: null
        temperature: 0.5
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: null
        temperature: 0.5
        # Lynch et al.'s MLP on the embeddings of the current and of one future frame; the
        # MSE scaled like C-BeT's kitchen offsets (1000).
        description: "GCBC: MLP on [observation, future goal], MSE"
        architecture: gcbc
        goal_rule: random_future
        model:
          window: 1
          goal_length: 1
          hidden: 256
          n_layer: 3
          dropout: 0.1
          action_loss_scale: 1000.0
          obs_keep: null
          goal_keep: null
        optimization:
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: null
        temperature: 0.5
        description: "C-BeT conditioned on the goal's completed tasks (7-D multi-hot) instead of goal frames"
        model:
          conditioning: label
          label_dim: 7
