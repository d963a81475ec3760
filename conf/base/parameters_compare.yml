# The paper's comparison on block push (Table 3 and the labels ablation): every method x
# seed trained on the same tables and bins, evaluated on the same saved goal sets.
# Every method is the train recipe (parameters_train.yml) with the overrides written here:
# first `common.optimization`, then the method's own recipe keys (architecture, model,
# optimization, goal_rule, temperature). Each override has its reason beside it; none is
# tuned against the evaluation. Sized so that the whole comparison runs within 90 minutes
# on 2 cores.
blockpush:
  compare:
    common:
      seeds: [0, 1, 2]
      parallel_seeds: 3         # seeds trained at once, one thread each (1.4x the throughput of one 2-thread run on 2 cores)
      goal_length: 3            # frames per saved goal; GCBC uses the last one
      num_goals: 50             # per goal set, as `evaluate`
      goal_seed: 0              # the same held-out and training goals as `evaluate`
      evaluate:
        rollouts_per_goal: 2
        max_steps: 300
        workers: 2
        videos: 1               # one filmed rollout per method (first seed), for the notebook
        camera_size: 96
      # The train recipe with fewer epochs, so 12 transformer runs fit the budget; the same
      # for every method, so they differ only in what the comparison asks them to differ in.
      optimization:
        epochs: 35
        lr: 0.001               # the main job's schedule (parameters_train.yml), said again so the comparison's figures stay its own
        validation_batches: 20
    methods:
      cbet:
        paper_score: 0.90       # Table 3 (shown beside, never used)
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: 0.35
        # The paper's Decision-Transformer-like variant: the same trunk, goals and schedule;
        # one continuous action per token, MSE scaled like C-BeT's offset loss (actions ~1e-2).
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: 0.34
        # Unconditional: no goal tokens, so it sees the same windows with nothing to steer it.
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: 0.06
        # Lynch et al.'s baseline: an MLP on [observation, goal], goals relabelled uniformly
        # from the same episode's future (hindsight relabelling), MSE. An MLP trains far
        # faster per step than the transformer, so it gets more epochs, a bigger batch and
        # a shorter warm-up within a similar wall time; 3 x 256 GELU layers with dropout 0.1
        # are the usual size for 16-D block-push states. (Another architecture: its model
        # starts from these keys, not from C-BeT's.)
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
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          epochs: 100
          batch_size: 256
          warmup_steps: 200
      wgcsl:
        paper_score: 0.10
        # Yang et al. 2022: GCSL weighted by gamma^(t'-t-1), the clipped exp-advantage of a TD
        # critic on the sparse reward of reaching the dataset's compact goal (both blocks' xy within 5 cm), and
        # a rising advantage percentile; hindsight goals from the episode's future. 3 x 256 MLPs
        # as its reference code; gamma from the mean episode length. MLPs train far faster per
        # step than the transformer: the GCBC baseline's epochs and batch.
        description: "WGCSL: weighted goal-conditioned supervised learning (TD critic, compact goals)"
        architecture: wgcsl
        goal_rule: random_future
        model:
          hidden: 256
          n_layer: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          epochs: 100
          batch_size: 256
          warmup_steps: 200
      gofar:
        paper_score: 0.04
        # Ma et al. 2022: a discriminator's logit on (achieved goal, goal) as reward, the value by
        # the chi-squared dual with each goal paired with its episode's first state, actions
        # regressed with weights relu(e + 1). No hindsight relabelling: each transition's goal
        # is its own episode's outcome (episode_end). gamma 0.98, 3 x 256 MLPs, as the paper.
        description: "GoFAR: goal-conditioned f-advantage regression (discriminator reward, chi-squared dual)"
        architecture: gofar
        goal_rule: episode_end
        model:
          hidden: 256
          n_layer: 3
          gamma: 0.98
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          lr: 0.0003            # at 1e-3 its value dual, chasing the discriminator's moving reward, fell
                                # to 1.4 of 2 on the toy reacher after 40 epochs (2.0 at 3e-4)
          epochs: 100
          batch_size: 256
          warmup_steps: 200
      cibc:
        paper_score: 0.01
        # Florence et al. 2021, conditioned on a goal frame: an energy MLP (pre-activation
        # ResNet, 8 layers of 128) on [two observations, goal, action], InfoNCE against 256
        # uniform counter-examples in the widened action box, the derivative-free optimiser to
        # act. 256 optimiser samples instead of the paper's 16,384, and few epochs: every
        # sample scores 257 actions in training (130 samples/s against WGCSL's 13,000) and every
        # env step 4 x 256 (block push: about 130 env steps/s at 256, 1.2 at 16,384 on 2 cores;
        # `python -m benchmarks.baselines`), so the paper's sizes would take days here.
        description: "C-IBC: implicit BC, energy over (observations, goal, action), derivative-free optimiser"
        architecture: ibc
        goal_rule: random_future
        model:
          window: 2
          goal_length: 1
          width: 128
          depth: 8
          counter_examples: 256
          inference_samples: 256
          inference_iterations: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          epochs: 5
          batch_size: 256
          warmup_steps: 200
      gti:
        paper_score: 0.04    # Table 3 (shown beside, never used)
        # Mandlekar et al. 2020, stage 1 as the C-BeT authors ran it: a cVAE goal network
        # q(z | s_t, s_t+10) / p(s_t+10 | s_t, z) and C-BeT's transformer trunk (continuous head)
        # conditioned on z; at rollout z is the posterior mean for (s_t, goal frame). Trunk
        # sizes, window, action scale and masks as C-BeT's here; the goal network reconstructs
        # the blocks' xy as its goal space (C-BeT's goal_keep).
        # KL weight 1e-4: robomimic's 1 collapses the posterior (models/gti.py).
        description: "GTI: cVAE goal network (z from current and goal frame) + transformer low level"
        architecture: gti
        goal_rule: random_future
        model:
          window: 5
          goal_length: 1
          subgoal_horizon: 10
          latent_dim: 16
          kl_weight: 0.0001
          n_layer: 4
          n_head: 4
          n_embd: 72
          dropout: 0.1
          action_loss_scale: 100000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
      ril:
        paper_score: 0.07    # Table 3 (shown beside, never used)
        # Gupta et al. 2019, relay imitation without the RL fine-tuning: a high-level MLP picks a
        # subgoal every H steps with a 5-component Gaussian mixture over the goal frame's kept
        # dims (a mode of play's subgoals, not their average), a low-level MLP heads for it; relay
        # relabelling with W_l = 24, W_h = 208, H = 24 (10 Hz: the paper's 30 and 260 steps at 12.5 Hz scaled by 0.8). GCBC's
        # MLP sizes, action scale, epochs and batch (models/relay.py).
        description: "RIL: relay imitation, a subgoal every H steps (mixture head) + goal-conditioned low level"
        architecture: relay
        goal_rule: random_future
        model:
          window: 25
          goal_length: 1
          high_horizon: 208
          replan_every: 24
          hidden: 256
          n_layer: 3
          mixtures: 5
          action_loss_scale: 100000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          epochs: 100
          batch_size: 256
          warmup_steps: 200
      play_lmp:
        paper_score: 0.02    # Table 3 (shown beside, never used)
        # Lynch et al. 2019: a bidirectional-GRU plan recogniser q(z | window), an MLP plan
        # proposer p(z | s_i, s_g), a GRU policy over (s_t, s_g, z) with a 5-component Gaussian
        # mixture over the normalised actions, loss NLL + 0.01 KL(q || p); kappa = 10 steps at 10 Hz (the paper's 32 at 30 Hz: about 1 s).
        # Half the windows take a far goal from the episode's future (our goals are episode
        # ends); at rollout z ~ p every kappa steps (models/play_lmp.py). Masks as C-BeT's.
        # GRUs of 128 and 10 epochs: every step of play starts a window and each step runs 3
        # GRU passes over it; on block push 256 and the common 35 epochs took 39 min a seed
        # and scored no higher (0.01 against 0.005; docs/hierarchical-baselines.md).
        description: "Play-LMP: latent plans from play (recogniser, proposer, recurrent policy)"
        architecture: play_lmp
        goal_rule: random_future
        model:
          window: 10
          goal_length: 1
          latent_dim: 32
          hidden: 128
          beta: 0.01
          far_goal_fraction: 0.5
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
          goal_keep: [0, 1, 3, 4]
        optimization:
          epochs: 10
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: 0.89        # the labels table
        # The paper's "labels" column: the play agent's mode (one of 4) as a one-hot label on
        # every token instead of goal tokens; at evaluation the goal episode's mode.
        description: "C-BeT conditioned on one-hot mode labels instead of goals"
        model:
          conditioning: label
          label_dim: 4

# The paper's kitchen row (Table 3): the same five methods x 3 seeds on the kitchen tables,
# evaluated on the same saved goal sets (the evaluate stage's protocol, fewer rollouts).
# Sized to fit a working session: measured 75 minutes on 2 cores (C-BeT's stage 21 minutes,
# GCBC's 6; docs/results.md). The train recipe's 12 epochs and 3 rollouts: about 2.5 hours.
kitchen:
  compare:
    common:
      seeds: [0, 1, 2]
      parallel_seeds: 3
      goal_length: 10
      num_goals: 20
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 2    # 20 goals x 2 per goal set and seed: 120 rollouts per method and goal set
        max_steps: 600
        workers: 2
        videos: 1
        camera_size: 128
      # The train recipe with 5 epochs instead of 12 (the same cosine schedule, compressed), the
      # same for every transformer method.
      optimization:
        epochs: 5
        validation_batches: 20
      # The paper's goal, the whole future frame (the main job conditions on the objects' joints
      # only, goal_keep: outcome); the methods on C-BeT's trunk keep it.
      model:
        goal_keep: observation   # obs_keep's 30 dims
    methods:
      cbet:
        paper_score: 2.80       # Table 3 (shown beside, never used)
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: 2.74
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: 1.77
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: 0.74
        # The same MLP baseline as on block push, on the 30-D observation and one future goal
        # frame relabelled from the episode's future; actions are joint velocities in [-1, 1],
        # so the MSE is scaled like C-BeT's kitchen offsets (1000).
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
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      wgcsl:
        paper_score: 1.17
        # Yang et al. 2022: GCSL weighted by gamma^(t'-t-1), the clipped exp-advantage of a TD
        # critic on the sparse reward of reaching the dataset's compact goal (every object joint within the env's 0.3), and
        # a rising advantage percentile; hindsight goals from the episode's future. 3 x 256 MLPs
        # as its reference code; gamma from the mean episode length. MLPs train far faster per
        # step than the transformer: the GCBC baseline's epochs and batch.
        description: "WGCSL: weighted goal-conditioned supervised learning (TD critic, compact goals)"
        architecture: wgcsl
        goal_rule: random_future
        model:
          hidden: 256
          n_layer: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      gofar:
        paper_score: 1.24
        # Ma et al. 2022: a discriminator's logit on (achieved goal, goal) as reward, the value by
        # the chi-squared dual with each goal paired with its episode's first state, actions
        # regressed with weights relu(e + 1). No hindsight relabelling: each transition's goal
        # is its own episode's outcome (episode_end). gamma 0.98, 3 x 256 MLPs, as the paper.
        description: "GoFAR: goal-conditioned f-advantage regression (discriminator reward, chi-squared dual)"
        architecture: gofar
        goal_rule: episode_end
        model:
          hidden: 256
          n_layer: 3
          gamma: 0.98
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          lr: 0.0003            # at 1e-3 its value dual, chasing the discriminator's moving reward, fell
                                # to 1.4 of 2 on the toy reacher after 40 epochs (2.0 at 3e-4)
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      cibc:
        paper_score: 0.13
        # Florence et al. 2021, conditioned on a goal frame: an energy MLP (pre-activation
        # ResNet, 8 layers of 128) on [two observations, goal, action], InfoNCE against 256
        # uniform counter-examples in the widened action box, the derivative-free optimiser to
        # act. 256 optimiser samples instead of the paper's 16,384, and few epochs: every
        # sample scores 257 actions in training (130 samples/s against WGCSL's 13,000) and every
        # env step 4 x 256 (block push: about 130 env steps/s at 256, 1.2 at 16,384 on 2 cores;
        # `python -m benchmarks.baselines`), so the paper's sizes would take days here.
        description: "C-IBC: implicit BC, energy over (observations, goal, action), derivative-free optimiser"
        architecture: ibc
        goal_rule: random_future
        model:
          window: 2
          goal_length: 1
          width: 128
          depth: 8
          counter_examples: 256
          inference_samples: 256
          inference_iterations: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 2
          batch_size: 256
          warmup_steps: 200
      gti:
        paper_score: 1.61    # Table 3 (shown beside, never used)
        # Mandlekar et al. 2020, stage 1 as the C-BeT authors ran it: a cVAE goal network
        # q(z | s_t, s_t+10) / p(s_t+10 | s_t, z) and C-BeT's transformer trunk (continuous head)
        # conditioned on z; at rollout z is the posterior mean for (s_t, goal frame). Trunk
        # sizes, window, action scale and masks as C-BeT's here; the goal network reconstructs
        # the kitchen's 30-D observation.
        # KL weight 1e-4: robomimic's 1 collapses the posterior (models/gti.py).
        description: "GTI: cVAE goal network (z from current and goal frame) + transformer low level"
        architecture: gti
        goal_rule: random_future
        model:
          window: 10
          goal_length: 1
          subgoal_horizon: 10
          latent_dim: 16
          kl_weight: 0.0001
          n_layer: 4
          n_head: 4
          n_embd: 96
          dropout: 0.1
          action_loss_scale: 1000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
      ril:
        paper_score: 0.39    # Table 3 (shown beside, never used)
        # Gupta et al. 2019, relay imitation without the RL fine-tuning: a high-level MLP picks a
        # subgoal every H steps with a 5-component Gaussian mixture over the goal frame's kept
        # dims (a mode of play's subgoals, not their average), a low-level MLP heads for it; relay
        # relabelling with W_l = 30, W_h = 260, H = 30 (the paper's, on the same kitchen at 12.5 Hz). GCBC's
        # MLP sizes, action scale, epochs and batch (models/relay.py).
        description: "RIL: relay imitation, a subgoal every H steps (mixture head) + goal-conditioned low level"
        architecture: relay
        goal_rule: random_future
        model:
          window: 31
          goal_length: 1
          high_horizon: 260
          replan_every: 30
          hidden: 256
          n_layer: 3
          mixtures: 5
          action_loss_scale: 1000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      play_lmp:
        paper_score: 0.04    # Table 3 (shown beside, never used)
        # Lynch et al. 2019: a bidirectional-GRU plan recogniser q(z | window), an MLP plan
        # proposer p(z | s_i, s_g), a GRU policy over (s_t, s_g, z) with a 5-component Gaussian
        # mixture over the normalised actions, loss NLL + 0.01 KL(q || p); kappa = 13 steps at 12.5 Hz (the paper's 32 at 30 Hz: about 1 s).
        # Half the windows take a far goal from the episode's future (our goals are episode
        # ends); at rollout z ~ p every kappa steps (models/play_lmp.py). Masks as C-BeT's.
        # GRUs of 128 and 10 epochs: every step of play starts a window and each step runs 3
        # GRU passes over it; on block push 256 and the common 35 epochs took 39 min a seed
        # and scored no higher (0.01 against 0.005; docs/hierarchical-baselines.md).
        description: "Play-LMP: latent plans from play (recogniser, proposer, recurrent policy)"
        architecture: play_lmp
        goal_rule: random_future
        model:
          window: 13
          goal_length: 1
          latent_dim: 32
          hidden: 128
          beta: 0.01
          far_goal_fraction: 0.5
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 10
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: 2.75        # the labels table (binary task labels)
        # The authors' one-hot goals: the goal episode's completed tasks as a 7-D multi-hot
        # label on every token (the recorder's label, BeT's task order) instead of goal tokens.
        description: "C-BeT conditioned on the goal's completed tasks (7-D multi-hot) instead of goals"
        model:
          conditioning: label
          label_dim: 7

# The fork road on its states (x, y, heading, speed): the five methods x 3 seeds, on the same
# route and goal-area goals as `evaluate`. The paper's CARLA row is on camera frames (the visual
# chain); these are the same methods with the simulator's state, for reference.
fork:
  compare:
    common:
      seeds: [0, 1, 2]
      parallel_seeds: 3
      goal_length: 3
      num_goals: 60
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 2
        max_steps: 350
        workers: 2
        videos: 1
        camera_size: 96
      optimization:
        epochs: 10
        validation_batches: 20
    methods:
      cbet:
        paper_score: 0.98       # Table 3, CARLA (shown beside, never used)
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: 0.62
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: 0.31
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: 0.04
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
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      wgcsl:
        paper_score: 0.02
        # Yang et al. 2022: GCSL weighted by gamma^(t'-t-1), the clipped exp-advantage of a TD
        # critic on the sparse reward of reaching the dataset's compact goal (the car within 5 m of the goal position), and
        # a rising advantage percentile; hindsight goals from the episode's future. 3 x 256 MLPs
        # as its reference code; gamma from the mean episode length. MLPs train far faster per
        # step than the transformer: the GCBC baseline's epochs and batch.
        description: "WGCSL: weighted goal-conditioned supervised learning (TD critic, compact goals)"
        architecture: wgcsl
        goal_rule: random_future
        model:
          hidden: 256
          n_layer: 3
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      gofar:
        paper_score: 0.72
        # Ma et al. 2022: a discriminator's logit on (achieved goal, goal) as reward, the value by
        # the chi-squared dual with each goal paired with its episode's first state, actions
        # regressed with weights relu(e + 1). No hindsight relabelling: each transition's goal
        # is its own episode's outcome (episode_end). gamma 0.98, 3 x 256 MLPs, as the paper.
        description: "GoFAR: goal-conditioned f-advantage regression (discriminator reward, chi-squared dual)"
        architecture: gofar
        goal_rule: episode_end
        model:
          hidden: 256
          n_layer: 3
          gamma: 0.98
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          lr: 0.0003            # at 1e-3 its value dual, chasing the discriminator's moving reward, fell
                                # to 1.4 of 2 on the toy reacher after 40 epochs (2.0 at 3e-4)
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      cibc:
        paper_score: 0.65
        # Florence et al. 2021, conditioned on a goal frame: an energy MLP (pre-activation
        # ResNet, 8 layers of 128) on [two observations, goal, action], InfoNCE against 256
        # uniform counter-examples in the widened action box, the derivative-free optimiser to
        # act. 256 optimiser samples instead of the paper's 16,384, and few epochs: every
        # sample scores 257 actions in training (130 samples/s against WGCSL's 13,000) and every
        # env step 4 x 256 (block push: about 130 env steps/s at 256, 1.2 at 16,384 on 2 cores;
        # `python -m benchmarks.baselines`), so the paper's sizes would take days here.
        description: "C-IBC: implicit BC, energy over (observations, goal, action), derivative-free optimiser"
        architecture: ibc
        goal_rule: random_future
        model:
          window: 2
          goal_length: 1
          width: 128
          depth: 8
          counter_examples: 256
          inference_samples: 256
          inference_iterations: 3
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          epochs: 5
          batch_size: 256
          warmup_steps: 200
      gti:
        paper_score: 0.74    # Table 3 (shown beside, never used)
        # Mandlekar et al. 2020, stage 1 as the C-BeT authors ran it: a cVAE goal network
        # q(z | s_t, s_t+10) / p(s_t+10 | s_t, z) and C-BeT's transformer trunk (continuous head)
        # conditioned on z; at rollout z is the posterior mean for (s_t, goal frame). Trunk
        # sizes, window, action scale and masks as C-BeT's here; the goal network reconstructs
        # where the car is (C-BeT's goal_keep).
        # KL weight 1e-4: robomimic's 1 collapses the posterior (models/gti.py).
        description: "GTI: cVAE goal network (z from current and goal frame) + transformer low level"
        architecture: gti
        goal_rule: random_future
        model:
          window: 5
          goal_length: 1
          subgoal_horizon: 10
          latent_dim: 16
          kl_weight: 0.0001
          n_layer: 4
          n_head: 4
          n_embd: 72
          dropout: 0.1
          action_loss_scale: 100.0
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
      ril:
        paper_score: 0.59    # Table 3 (shown beside, never used)
        # Gupta et al. 2019, relay imitation without the RL fine-tuning: a high-level MLP picks a
        # subgoal every H steps with a 5-component Gaussian mixture over the goal frame's kept
        # dims (a mode of play's subgoals, not their average), a low-level MLP heads for it; relay
        # relabelling with W_l = 24, W_h = 208, H = 24 (10 Hz: the paper's 30 and 260 steps at 12.5 Hz scaled by 0.8). GCBC's
        # MLP sizes, action scale, epochs and batch (models/relay.py).
        description: "RIL: relay imitation, a subgoal every H steps (mixture head) + goal-conditioned low level"
        architecture: relay
        goal_rule: random_future
        model:
          window: 25
          goal_length: 1
          high_horizon: 208
          replan_every: 24
          hidden: 256
          n_layer: 3
          mixtures: 5
          action_loss_scale: 100.0
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          epochs: 40
          batch_size: 256
          warmup_steps: 200
      play_lmp:
        paper_score: 0.0    # Table 3 (shown beside, never used)
        # Lynch et al. 2019: a bidirectional-GRU plan recogniser q(z | window), an MLP plan
        # proposer p(z | s_i, s_g), a GRU policy over (s_t, s_g, z) with a 5-component Gaussian
        # mixture over the normalised actions, loss NLL + 0.01 KL(q || p); kappa = 10 steps at 10 Hz (the paper's 32 at 30 Hz: about 1 s).
        # Half the windows take a far goal from the episode's future (our goals are episode
        # ends); at rollout z ~ p every kappa steps (models/play_lmp.py). Masks as C-BeT's.
        # GRUs of 128 and 10 epochs: every step of play starts a window and each step runs 3
        # GRU passes over it; on block push 256 and the common 35 epochs took 39 min a seed
        # and scored no higher (0.01 against 0.005; docs/hierarchical-baselines.md).
        description: "Play-LMP: latent plans from play (recogniser, proposer, recurrent policy)"
        architecture: play_lmp
        goal_rule: random_future
        model:
          window: 10
          goal_length: 1
          latent_dim: 32
          hidden: 128
          beta: 0.01
          far_goal_fraction: 0.5
          obs_keep: [0, 1, 2, 3]
          goal_keep: [0, 1]
        optimization:
          epochs: 10
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: 1.0         # the labels table (one-hot route)
        description: "C-BeT conditioned on the route driven (one-hot) instead of goals"
        model:
          conditioning: label
          label_dim: 2

# The state-based methods on the visual kitchen's play (its 30-D observation): the reference
# for the camera comparison (parameters_compare_visual.yml).
kitchen_visual:
  compare:
    common:
      seeds: [0, 1, 2]
      parallel_seeds: 3
      goal_length: 10
      num_goals: 20
      goal_seed: 0
      evaluate:
        rollouts_per_goal: 2    # 20 goals x 2 per goal set and seed: 120 rollouts per method and goal set
        max_steps: 600
        workers: 2
        videos: 1
        camera_size: 128
      # The train recipe with 5 epochs instead of 12 (the same cosine schedule, compressed), the
      # same for every transformer method.
      optimization:
        epochs: 5
        validation_batches: 20
    methods:
      cbet:
        paper_score: null      # the paper has no state-based row for its real kitchen
        description: "C-BeT: goal tokens + k-means bins and offsets (multimodal)"
      cbet_unimodal:
        paper_score: null      # the paper has no state-based row for its real kitchen
        description: "unimodal C-BeT: same trunk and goals, continuous head, MSE, no bins"
        model:
          action_head: continuous
      bet:
        paper_score: null      # the paper has no state-based row for its real kitchen
        description: "BeT: C-BeT without goal tokens (unconditional)"
        model:
          conditioning: none
      gcbc:
        paper_score: null      # the paper has no state-based row for its real kitchen
        # The same MLP baseline as on block push, on the 30-D observation and one future goal
        # frame relabelled from the episode's future; actions are joint velocities in [-1, 1],
        # so the MSE is scaled like C-BeT's kitchen offsets (1000).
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
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      wgcsl:
        paper_score: null
        # Yang et al. 2022: GCSL weighted by gamma^(t'-t-1), the clipped exp-advantage of a TD
        # critic on the sparse reward of reaching the dataset's compact goal (every object joint within the env's 0.3), and
        # a rising advantage percentile; hindsight goals from the episode's future. 3 x 256 MLPs
        # as its reference code; gamma from the mean episode length. MLPs train far faster per
        # step than the transformer: the GCBC baseline's epochs and batch.
        description: "WGCSL: weighted goal-conditioned supervised learning (TD critic, compact goals)"
        architecture: wgcsl
        goal_rule: random_future
        model:
          hidden: 256
          n_layer: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      gofar:
        paper_score: null
        # Ma et al. 2022: a discriminator's logit on (achieved goal, goal) as reward, the value by
        # the chi-squared dual with each goal paired with its episode's first state, actions
        # regressed with weights relu(e + 1). No hindsight relabelling: each transition's goal
        # is its own episode's outcome (episode_end). gamma 0.98, 3 x 256 MLPs, as the paper.
        description: "GoFAR: goal-conditioned f-advantage regression (discriminator reward, chi-squared dual)"
        architecture: gofar
        goal_rule: episode_end
        model:
          hidden: 256
          n_layer: 3
          gamma: 0.98
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          lr: 0.0003            # at 1e-3 its value dual, chasing the discriminator's moving reward, fell
                                # to 1.4 of 2 on the toy reacher after 40 epochs (2.0 at 3e-4)
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      cibc:
        paper_score: null
        # Florence et al. 2021, conditioned on a goal frame: an energy MLP (pre-activation
        # ResNet, 8 layers of 128) on [two observations, goal, action], InfoNCE against 256
        # uniform counter-examples in the widened action box, the derivative-free optimiser to
        # act. 256 optimiser samples instead of the paper's 16,384, and few epochs: every
        # sample scores 257 actions in training (130 samples/s against WGCSL's 13,000) and every
        # env step 4 x 256 (block push: about 130 env steps/s at 256, 1.2 at 16,384 on 2 cores;
        # `python -m benchmarks.baselines`), so the paper's sizes would take days here.
        description: "C-IBC: implicit BC, energy over (observations, goal, action), derivative-free optimiser"
        architecture: ibc
        goal_rule: random_future
        model:
          window: 2
          goal_length: 1
          width: 128
          depth: 8
          counter_examples: 256
          inference_samples: 256
          inference_iterations: 3
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 2
          batch_size: 256
          warmup_steps: 200
      gti:
        paper_score: null      # the paper has no state-based row for its real kitchen
        # Mandlekar et al. 2020, stage 1 as the C-BeT authors ran it: a cVAE goal network
        # q(z | s_t, s_t+10) / p(s_t+10 | s_t, z) and C-BeT's transformer trunk (continuous head)
        # conditioned on z; at rollout z is the posterior mean for (s_t, goal frame). Trunk
        # sizes, window, action scale and masks as C-BeT's here; the goal network reconstructs
        # the kitchen's 30-D observation.
        # KL weight 1e-4: robomimic's 1 collapses the posterior (models/gti.py).
        description: "GTI: cVAE goal network (z from current and goal frame) + transformer low level"
        architecture: gti
        goal_rule: random_future
        model:
          window: 10
          goal_length: 1
          subgoal_horizon: 10
          latent_dim: 16
          kl_weight: 0.0001
          n_layer: 4
          n_head: 4
          n_embd: 96
          dropout: 0.1
          action_loss_scale: 1000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
      ril:
        paper_score: null      # the paper has no state-based row for its real kitchen
        # Gupta et al. 2019, relay imitation without the RL fine-tuning: a high-level MLP picks a
        # subgoal every H steps with a 5-component Gaussian mixture over the goal frame's kept
        # dims (a mode of play's subgoals, not their average), a low-level MLP heads for it; relay
        # relabelling with W_l = 30, W_h = 260, H = 30 (the paper's, on the same kitchen at 12.5 Hz). GCBC's
        # MLP sizes, action scale, epochs and batch (models/relay.py).
        description: "RIL: relay imitation, a subgoal every H steps (mixture head) + goal-conditioned low level"
        architecture: relay
        goal_rule: random_future
        model:
          window: 31
          goal_length: 1
          high_horizon: 260
          replan_every: 30
          hidden: 256
          n_layer: 3
          mixtures: 5
          action_loss_scale: 1000.0
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 20
          batch_size: 256
          warmup_steps: 200
      play_lmp:
        paper_score: null      # the paper has no state-based row for its real kitchen
        # Lynch et al. 2019: a bidirectional-GRU plan recogniser q(z | window), an MLP plan
        # proposer p(z | s_i, s_g), a GRU policy over (s_t, s_g, z) with a 5-component Gaussian
        # mixture over the normalised actions, loss NLL + 0.01 KL(q || p); kappa = 13 steps at 12.5 Hz (the paper's 32 at 30 Hz: about 1 s).
        # Half the windows take a far goal from the episode's future (our goals are episode
        # ends); at rollout z ~ p every kappa steps (models/play_lmp.py). Masks as C-BeT's.
        # GRUs of 128 and 10 epochs: every step of play starts a window and each step runs 3
        # GRU passes over it; on block push 256 and the common 35 epochs took 39 min a seed
        # and scored no higher (0.01 against 0.005; docs/hierarchical-baselines.md).
        description: "Play-LMP: latent plans from play (recogniser, proposer, recurrent policy)"
        architecture: play_lmp
        goal_rule: random_future
        model:
          window: 13
          goal_length: 1
          latent_dim: 32
          hidden: 128
          beta: 0.01
          far_goal_fraction: 0.5
          obs_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
          goal_keep: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29]
        optimization:
          epochs: 10
          batch_size: 256
          warmup_steps: 200
      cbet_labels:
        paper_score: null      # the paper has no state-based row for its real kitchen
        # The authors' one-hot goals: the goal episode's completed tasks as a 7-D multi-hot
        # label on every token (the recorder's label, BeT's task order) instead of goal tokens.
        description: "C-BeT conditioned on the goal's completed tasks (7-D multi-hot) instead of goals"
        model:
          conditioning: label
          label_dim: 7
