# The pipeline as DVC stages; each stage runs one Kedro pipeline, which logs an MLflow run.
# Parameters come from conf/base (what DVC tracks); `dvc exp run -S` edits those files.
stages:
  collect:
    cmd: kedro run --pipelines collect
    deps:
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/pipelines/collect
    params:
      - conf/base/parameters_collect.yml:
          - collect
    outs:
      - data/01_raw/blockpush
    metrics:
      - data/08_reporting/blockpush/collect_metrics.json:
          cache: false

  ingest:
    cmd: kedro run --pipelines ingest
    deps:
      - data/01_raw/blockpush
      - src/cbet_pipeline/data
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/datasets.py
      - src/cbet_pipeline/pipelines/ingest
    params:
      - conf/base/parameters_ingest.yml:
          - ingest
    outs:
      - data/02_intermediate/blockpush   # steps + episodes tables and ingest_report.json, one unit
      - data/08_reporting/blockpush/play_data.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/ingest_metrics.json:
          cache: false

  bins:
    cmd: kedro run --pipelines bins
    deps:
      - data/02_intermediate/blockpush
      - src/cbet_pipeline/models/bins.py
      - src/cbet_pipeline/pipelines/bins
    params:
      - conf/base/parameters_bins.yml:
          - bins
    outs:
      - data/06_models/blockpush/bins
      - data/08_reporting/blockpush/action_bins.png:
          cache: false
      - data/08_reporting/blockpush/action_bins.json:
          cache: false

  train:
    cmd: kedro run --pipelines train
    deps:
      - data/02_intermediate/blockpush
      - data/06_models/blockpush/bins
      - src/cbet_pipeline/models
      - src/cbet_pipeline/seeding.py
      - src/cbet_pipeline/data/windows.py
      - src/cbet_pipeline/policy.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/pipelines/train
    params:
      - conf/base/parameters_train.yml:
          - train
    outs:
      - data/06_models/blockpush/cbet
      # the resumable checkpoint survives an interrupted `dvc repro` (DVC would delete a plain out)
      - data/06_models/blockpush/checkpoints:
          persist: true
          cache: false
      - data/08_reporting/blockpush/train_loss.png:
          cache: false
      - data/08_reporting/blockpush/cbet_model_registration.json:
          cache: false
    metrics:
      - data/08_reporting/blockpush/train_metrics.json:
          cache: false
    plots:
      - data/08_reporting/blockpush/train_history.json:
          cache: false
          x: epoch
          y: validation_loss

  evaluate:
    cmd: kedro run --pipelines evaluate
    deps:
      - data/02_intermediate/blockpush
      - data/06_models/blockpush/cbet
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/policy.py
      - src/cbet_pipeline/pipelines/evaluate
    params:
      - conf/base/parameters_evaluate.yml:
          - evaluate
    outs:
      - data/08_reporting/blockpush/videos:
          cache: false
      - data/08_reporting/blockpush/goal_set_heldout.json:
          cache: false
      - data/08_reporting/blockpush/goal_set_train.json:
          cache: false
      - data/08_reporting/blockpush/evaluation_rollouts.csv:
          cache: false
      - data/08_reporting/blockpush/evaluation_mode_confusion.md:
          cache: false
      - data/08_reporting/blockpush/evaluation_trajectories.png:
          cache: false
      - data/08_reporting/blockpush/evaluation_mode_confusion.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/evaluation_metrics.json:
          cache: false

  # ------------------------------------------------ the visual chain (issue 4): `dvc repro evaluate_visual`
  encode:
    cmd: kedro run --pipelines encode
    deps:
      - data/01_raw/blockpush
      - data/02_intermediate/blockpush
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/models/keypoints.py
      - src/cbet_pipeline/seeding.py
      - src/cbet_pipeline/pipelines/encode
    params:
      - conf/base/parameters_encode.yml:
          - encode
    outs:
      - data/06_models/blockpush/visual_encoder
      - data/04_feature/blockpush
      - data/08_reporting/blockpush/visual/byol_history.json:
          cache: false
      - data/08_reporting/blockpush/visual/byol_loss.png:
          cache: false
      - data/08_reporting/blockpush/visual/representation_diagnostic.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/visual/encode_metrics.json:
          cache: false

  train_visual:
    cmd: kedro run --pipelines train_visual
    deps:
      - data/01_raw/blockpush
      - data/02_intermediate/blockpush
      - data/04_feature/blockpush
      - data/06_models/blockpush/visual_encoder
      - data/06_models/blockpush/bins
      - src/cbet_pipeline/models
      - src/cbet_pipeline/seeding.py
      - src/cbet_pipeline/data/windows.py
      - src/cbet_pipeline/encoders/features.py
      - src/cbet_pipeline/policy.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/encoders/diagnostic.py
      - src/cbet_pipeline/evaluation/readout.py
      - src/cbet_pipeline/pipelines/train
    params:
      - conf/base/parameters_train_visual.yml:
          - train_visual
    outs:
      - data/06_models/blockpush/visual_cbet
      - data/06_models/blockpush/checkpoints_visual:
          persist: true
          cache: false
      - data/08_reporting/blockpush/visual/train_loss.png:
          cache: false
      - data/08_reporting/blockpush/visual/cbet_model_registration.json:
          cache: false
    metrics:
      - data/08_reporting/blockpush/visual/train_metrics.json:
          cache: false
    plots:
      - data/08_reporting/blockpush/visual/train_history.json:
          cache: false
          x: epoch
          y: validation_loss

  evaluate_visual:
    cmd: kedro run --pipelines evaluate_visual
    deps:
      - data/02_intermediate/blockpush
      - data/04_feature/blockpush
      - data/06_models/blockpush/visual_cbet
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/encoders/features.py
      - src/cbet_pipeline/models/keypoint_cbet.py
      - src/cbet_pipeline/models/keypoints.py
      - src/cbet_pipeline/policy.py
      - src/cbet_pipeline/pipelines/evaluate
    params:
      - conf/base/parameters_evaluate_visual.yml:
          - evaluate_visual
    outs:
      - data/08_reporting/blockpush/visual/videos:
          cache: false
      - data/08_reporting/blockpush/visual/goal_set_heldout.json:
          cache: false
      - data/08_reporting/blockpush/visual/goal_set_train.json:
          cache: false
      - data/08_reporting/blockpush/visual/evaluation_rollouts.csv:
          cache: false
      - data/08_reporting/blockpush/visual/evaluation_mode_confusion.md:
          cache: false
      - data/08_reporting/blockpush/visual/evaluation_trajectories.png:
          cache: false
      - data/08_reporting/blockpush/visual/evaluation_mode_confusion.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/visual/evaluation_metrics.json:
          cache: false

  # ------------------------------------------------ the comparison (issue 5): `dvc repro compare_summary`
  compare_goals:
    cmd: kedro run --pipelines compare_goals
    deps:
      - data/02_intermediate/blockpush
      - src/cbet_pipeline/evaluation/goals.py
      - src/cbet_pipeline/pipelines/compare
    params:
      - conf/base/parameters_compare.yml:
          - compare.common
    outs:
      - data/07_model_output/blockpush/compare/goal_sets.json

  compare_method:
    foreach: [cbet, cbet_unimodal, bet, gcbc, cbet_labels]
    do:
      cmd: kedro run --pipelines compare_${item}
      deps:
        - data/02_intermediate/blockpush
        - data/06_models/blockpush/bins
        - data/07_model_output/blockpush/compare/goal_sets.json
        - src/cbet_pipeline/models
        - src/cbet_pipeline/seeding.py
        - src/cbet_pipeline/data/windows.py
        - src/cbet_pipeline/policy.py
        - src/cbet_pipeline/fitting.py
        - src/cbet_pipeline/evaluation
        - src/cbet_pipeline/comparison.py
        - src/cbet_pipeline/pipelines/compare
      params:
        - conf/base/parameters_compare.yml:
            - compare.common
            - compare.methods.${item}
      outs:
        - data/07_model_output/blockpush/compare/${item}

  compare_summary:
    cmd: kedro run --pipelines compare_summary
    deps:
      - data/07_model_output/blockpush/compare/cbet
      - data/07_model_output/blockpush/compare/cbet_unimodal
      - data/07_model_output/blockpush/compare/bet
      - data/07_model_output/blockpush/compare/gcbc
      - data/07_model_output/blockpush/compare/cbet_labels
      - src/cbet_pipeline/comparison.py
      - src/cbet_pipeline/pipelines/compare
    outs:
      - data/08_reporting/blockpush/compare/comparison.csv:
          cache: false
      - data/08_reporting/blockpush/compare/comparison.md:
          cache: false
      - data/08_reporting/blockpush/compare/comparison.png:
          cache: false
    metrics:
      - data/08_reporting/blockpush/compare/compare_metrics.json:
          cache: false
