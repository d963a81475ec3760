# The pipeline as DVC stages; each stage runs one Kedro pipeline, which logs an MLflow run.
# Parameters come from conf/base (what DVC tracks); `dvc exp run -S` edits those files.
# Every stage runs once per dataset (a Kedro namespace): `dvc repro evaluate@blockpush`.
vars:
  - datasets: [blockpush, kitchen, fork, kitchen_visual]   # the datasets of cbet_pipeline.envs.registry that have recordings here
  - state_datasets: [blockpush, kitchen, fork]   # those whose policies and comparison also run on the simulator's state
  - visual_datasets: [blockpush, fork, kitchen_visual]   # those recorded with cameras (the visual chain)
  - visual_compare_datasets: [fork, kitchen_visual]   # those whose comparison also runs on camera features (compare_visual)
  - scene_datasets: [kitchen_visual]       # those whose visual policy is also evaluated in changed scenes (distractors)
  # Where each dataset's ingest and export read its play: our recordings, made by the collect
  # stage, or a dataset in another format through an import env (conf/import_bet,
  # import_minari, import_lerobot), e.g.
  #   kitchen: {run_options: --env import_minari, source: data/01_raw/imported/kitchen}
  # The source folder is then the ingest stage's dependency (a changed dataset reruns ingest
  # and everything after it) and the collect stage is not needed.
  - sources:
      blockpush: {run_options: "", source: data/01_raw/blockpush}
      kitchen: {run_options: "", source: data/01_raw/kitchen}
      fork: {run_options: "", source: data/01_raw/fork}
      kitchen_visual: {run_options: "", source: data/01_raw/kitchen_visual}

stages:
  collect:
    matrix:
      dataset: ${datasets}
    cmd: kedro run --pipelines collect --namespaces ${item.dataset}
    deps:
      - src/cbet_pipeline/data
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/pipelines/collect
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/foreign.py
      - src/cbet_pipeline/datasets/recordings.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_collect.yml:
          - ${item.dataset}.collect
    outs:
      - data/01_raw/${item.dataset}
    metrics:
      - data/08_reporting/${item.dataset}/collect_metrics.json

  ingest:
    foreach: ${sources}
    do:
      cmd: kedro run ${item.run_options} --pipelines ingest --namespaces ${key}
      deps:
        - ${item.source}
        - src/cbet_pipeline/data
        - src/cbet_pipeline/envs
        - src/cbet_pipeline/pipelines/ingest
        - src/cbet_pipeline/recording
        - src/cbet_pipeline/__init__.py
        - src/cbet_pipeline/configs.py
        - src/cbet_pipeline/datasets/__init__.py
        - src/cbet_pipeline/datasets/base.py
        - src/cbet_pipeline/datasets/description.py
        - src/cbet_pipeline/datasets/foreign.py
        - src/cbet_pipeline/datasets/recordings.py
        - src/cbet_pipeline/datasets/tables.py
        - src/cbet_pipeline/files.py
        - src/cbet_pipeline/metrics.py
        - src/cbet_pipeline/pipelines/__init__.py
        - src/cbet_pipeline/processes.py
        - src/cbet_pipeline/progress.py
        - src/cbet_pipeline/seeding.py
      params:
        - conf/base/parameters_ingest.yml:
            - ${key}.ingest
      outs:
        - data/02_intermediate/${key}   # steps + episodes tables and ingest_report.json, one unit
        - data/08_reporting/${key}/play_data.png
      metrics:
        - data/08_reporting/${key}/ingest_metrics.json

  export:   # the tables in the field's formats (Minari, LeRobot v3): `dvc repro export@kitchen`
    foreach: ${sources}
    do:
      cmd: kedro run ${item.run_options} --pipelines export --namespaces ${key}
      deps:
        - ${item.source}   # the camera videos
        - data/02_intermediate/${key}
        - src/cbet_pipeline/data
        - src/cbet_pipeline/envs
        - src/cbet_pipeline/pipelines/export
        - src/cbet_pipeline/recording
        - src/cbet_pipeline/__init__.py
        - src/cbet_pipeline/configs.py
        - src/cbet_pipeline/datasets/__init__.py
        - src/cbet_pipeline/datasets/base.py
        - src/cbet_pipeline/datasets/description.py
        - src/cbet_pipeline/datasets/foreign.py
        - src/cbet_pipeline/datasets/recordings.py
        - src/cbet_pipeline/datasets/tables.py
        - src/cbet_pipeline/files.py
        - src/cbet_pipeline/pipelines/__init__.py
        - src/cbet_pipeline/processes.py
        - src/cbet_pipeline/progress.py
        - src/cbet_pipeline/seeding.py
      outs:
        - data/09_export/${key}

  bins:
    matrix:
      dataset: ${datasets}
    cmd: kedro run --pipelines bins --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - src/cbet_pipeline/data
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/bins
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/bins.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
    params:
      - conf/base/parameters_bins.yml:
          - ${item.dataset}.bins
    outs:
      - data/06_models/${item.dataset}/bins
      - data/08_reporting/${item.dataset}/action_bins.png
      - data/08_reporting/${item.dataset}/action_bins.json

  train:
    matrix:
      dataset: ${state_datasets}
    cmd: kedro run --pipelines train --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/06_models/${item.dataset}/bins
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/bins.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/policy.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/datasets/tracking.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_train.yml:
          - ${item.dataset}.train
    outs:
      - data/06_models/${item.dataset}/cbet
      # not an out: the resumable checkpoint in data/06_models/<dataset>/checkpoints, which must
      # survive an interrupted `dvc repro` (DVC deletes a stage's outs before running it) and which
      # a fresh clone lacks (a missing uncached out reads "deleted" to `dvc status` after `dvc pull`,
      # and `dvc repro` would train again): docs/scaling.md#dvc-remotes
      - data/08_reporting/${item.dataset}/train_loss.png
      - data/08_reporting/${item.dataset}/cbet_model_registration.json
    metrics:
      - data/08_reporting/${item.dataset}/train_metrics.json
    plots:
      - data/08_reporting/${item.dataset}/train_history.json:
          x: epoch
          y: validation_loss

  evaluate:
    matrix:
      dataset: ${state_datasets}
    cmd: kedro run --pipelines evaluate --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/06_models/${item.dataset}/cbet
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/evaluate
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/goals.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/policy.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/datasets/tracking.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_evaluate.yml:
          - ${item.dataset}.evaluate
    outs:
      - data/08_reporting/${item.dataset}/videos
      - data/08_reporting/${item.dataset}/goal_set_heldout.json
      - data/08_reporting/${item.dataset}/goal_set_train.json
      - data/08_reporting/${item.dataset}/evaluation_rollouts.csv
      - data/08_reporting/${item.dataset}/evaluation_mode_confusion.md
      - data/08_reporting/${item.dataset}/evaluation_trajectories.png
      - data/08_reporting/${item.dataset}/evaluation_mode_confusion.png
    metrics:
      - data/08_reporting/${item.dataset}/evaluation_metrics.json

  # ------------------------------------------------ the visual chain (issue 4): `dvc repro evaluate_visual`
  encode:
    matrix:
      dataset: ${visual_datasets}
    cmd: kedro run --pipelines encode --namespaces ${item.dataset}
    deps:
      - data/01_raw/${item.dataset}
      - data/02_intermediate/${item.dataset}
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/encode
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/encoders.py
      - src/cbet_pipeline/datasets/foreign.py
      - src/cbet_pipeline/datasets/recordings.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_encode.yml:
          - ${item.dataset}.encode
    outs:
      - data/06_models/${item.dataset}/visual_encoder
      - data/04_feature/${item.dataset}
      - data/08_reporting/${item.dataset}/visual/byol_history.json
      - data/08_reporting/${item.dataset}/visual/byol_loss.png
      - data/08_reporting/${item.dataset}/visual/representation_diagnostic.png
    metrics:
      - data/08_reporting/${item.dataset}/visual/encode_metrics.json

  train_visual:
    matrix:
      dataset: ${visual_datasets}
    cmd: kedro run --pipelines train_visual --namespaces ${item.dataset}
    deps:
      - data/01_raw/${item.dataset}
      - data/02_intermediate/${item.dataset}
      - data/04_feature/${item.dataset}
      - data/06_models/${item.dataset}/visual_encoder
      - data/06_models/${item.dataset}/bins
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/bins.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/encoders.py
      - src/cbet_pipeline/datasets/foreign.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/policy.py
      - src/cbet_pipeline/datasets/recordings.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/datasets/tracking.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_train.yml:      # the recipe train_visual overrides
          - ${item.dataset}.train
      - conf/base/parameters_train_visual.yml:
          - ${item.dataset}.train_visual
    outs:
      - data/06_models/${item.dataset}/visual_cbet
      # not an out, as in train: the resumable checkpoint in data/06_models/<dataset>/checkpoints_visual
      - data/08_reporting/${item.dataset}/visual/train_loss.png
      - data/08_reporting/${item.dataset}/visual/cbet_model_registration.json
    metrics:
      - data/08_reporting/${item.dataset}/visual/train_metrics.json
    plots:
      - data/08_reporting/${item.dataset}/visual/train_history.json:
          x: epoch
          y: validation_loss

  evaluate_visual:
    matrix:
      dataset: ${visual_datasets}
    cmd: kedro run --pipelines evaluate_visual --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/04_feature/${item.dataset}
      - data/06_models/${item.dataset}/visual_cbet
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/evaluate
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/encoders.py
      - src/cbet_pipeline/datasets/goals.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/policy.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/datasets/tracking.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_evaluate_visual.yml:
          - ${item.dataset}.evaluate_visual
    outs:
      - data/08_reporting/${item.dataset}/visual/videos
      - data/08_reporting/${item.dataset}/visual/goal_set_heldout.json
      - data/08_reporting/${item.dataset}/visual/goal_set_train.json
      - data/08_reporting/${item.dataset}/visual/evaluation_rollouts.csv
      - data/08_reporting/${item.dataset}/visual/evaluation_mode_confusion.md
      - data/08_reporting/${item.dataset}/visual/evaluation_trajectories.png
      - data/08_reporting/${item.dataset}/visual/evaluation_mode_confusion.png
    metrics:
      - data/08_reporting/${item.dataset}/visual/evaluation_metrics.json

  evaluate_visual_scenes:   # the paper's distractors: `dvc repro evaluate_visual_scenes@kitchen_visual`
    matrix:
      dataset: ${scene_datasets}
    cmd: kedro run --pipelines evaluate_visual_scenes --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/04_feature/${item.dataset}
      - data/06_models/${item.dataset}/visual_cbet
      - data/08_reporting/${item.dataset}/visual/goal_set_train.json
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/evaluate
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/encoders.py
      - src/cbet_pipeline/datasets/goals.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/policy.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/datasets/tracking.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_evaluate_visual_scenes.yml:
          - ${item.dataset}.evaluate_visual_scenes
    outs:
      - data/08_reporting/${item.dataset}/visual_scenes/videos
      - data/08_reporting/${item.dataset}/visual_scenes/evaluation_rollouts.csv
      - data/08_reporting/${item.dataset}/visual_scenes/evaluation_tables.md
    metrics:
      - data/08_reporting/${item.dataset}/visual_scenes/evaluation_metrics.json

  # ------------------------------------------------ the comparison (issue 5): `dvc repro compare_summary`
  compare_goals:
    matrix:
      dataset: ${state_datasets}
    cmd: kedro run --pipelines compare_goals --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_compare.yml:
          - ${item.dataset}.compare.common
    outs:
      - data/07_model_output/${item.dataset}/compare/goal_sets.json

  compare_method:
    matrix:
      dataset: ${state_datasets}
      method: [cbet, cbet_unimodal, bet, gcbc, wgcsl, gofar, cibc, gti, ril, play_lmp, cbet_labels]
    cmd: kedro run --pipelines compare_${item.method} --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/06_models/${item.dataset}/bins
      - data/07_model_output/${item.dataset}/compare/goal_sets.json
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/bins.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_train.yml:      # the recipe every method overrides
          - ${item.dataset}.train
      - conf/base/parameters_compare.yml:
          - ${item.dataset}.compare.common
          - ${item.dataset}.compare.methods.${item.method}
    outs:
      - data/07_model_output/${item.dataset}/compare/${item.method}

  compare_summary:
    matrix:
      dataset: ${state_datasets}
    cmd: kedro run --pipelines compare_summary --namespaces ${item.dataset}
    deps:
      - data/07_model_output/${item.dataset}/compare/cbet
      - data/07_model_output/${item.dataset}/compare/cbet_unimodal
      - data/07_model_output/${item.dataset}/compare/bet
      - data/07_model_output/${item.dataset}/compare/gcbc
      - data/07_model_output/${item.dataset}/compare/wgcsl
      - data/07_model_output/${item.dataset}/compare/gofar
      - data/07_model_output/${item.dataset}/compare/cibc
      - data/07_model_output/${item.dataset}/compare/gti
      - data/07_model_output/${item.dataset}/compare/ril
      - data/07_model_output/${item.dataset}/compare/play_lmp
      - data/07_model_output/${item.dataset}/compare/cbet_labels
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    outs:
      - data/08_reporting/${item.dataset}/compare/comparison.csv
      - data/08_reporting/${item.dataset}/compare/comparison.md
      - data/08_reporting/${item.dataset}/compare/comparison.png
    metrics:
      - data/08_reporting/${item.dataset}/compare/compare_metrics.json

  # ------------------------------------------------ the comparison on camera features: `dvc repro compare_visual_summary@fork`
  compare_visual_goals:
    matrix:
      dataset: ${visual_compare_datasets}
    cmd: kedro run --pipelines compare_visual_goals --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_compare_visual.yml:
          - ${item.dataset}.compare_visual.common
    outs:
      - data/07_model_output/${item.dataset}/compare_visual/goal_sets.json

  compare_visual_method:
    matrix:
      dataset: ${visual_compare_datasets}
      method: [cbet, cbet_unimodal, bet, gcbc, cbet_labels]
    cmd: kedro run --pipelines compare_visual_${item.method} --namespaces ${item.dataset}
    deps:
      - data/02_intermediate/${item.dataset}
      - data/04_feature/${item.dataset}
      - data/06_models/${item.dataset}/visual_encoder
      - data/06_models/${item.dataset}/bins
      - data/07_model_output/${item.dataset}/compare_visual/goal_sets.json
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/base.py
      - src/cbet_pipeline/datasets/bins.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/datasets/encoders.py
      - src/cbet_pipeline/datasets/paths.py
      - src/cbet_pipeline/datasets/tables.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    params:
      - conf/base/parameters_train.yml:
          - ${item.dataset}.train
      - conf/base/parameters_train_visual.yml:
          - ${item.dataset}.train_visual
      - conf/base/parameters_compare_visual.yml:
          - ${item.dataset}.compare_visual.common
          - ${item.dataset}.compare_visual.methods.${item.method}
    outs:
      - data/07_model_output/${item.dataset}/compare_visual/${item.method}

  compare_visual_summary:
    matrix:
      dataset: ${visual_compare_datasets}
    cmd: kedro run --pipelines compare_visual_summary --namespaces ${item.dataset}
    deps:
      - data/07_model_output/${item.dataset}/compare_visual/goal_sets.json
      - data/07_model_output/${item.dataset}/compare_visual/cbet
      - data/07_model_output/${item.dataset}/compare_visual/cbet_unimodal
      - data/07_model_output/${item.dataset}/compare_visual/bet
      - data/07_model_output/${item.dataset}/compare_visual/gcbc
      - data/07_model_output/${item.dataset}/compare_visual/cbet_labels
      - src/cbet_pipeline/comparison
      - src/cbet_pipeline/data
      - src/cbet_pipeline/encoders
      - src/cbet_pipeline/envs
      - src/cbet_pipeline/evaluation
      - src/cbet_pipeline/models
      - src/cbet_pipeline/pipelines/compare
      - src/cbet_pipeline/pipelines/train
      - src/cbet_pipeline/policy
      - src/cbet_pipeline/recording
      - src/cbet_pipeline/tracking
      - src/cbet_pipeline/__init__.py
      - src/cbet_pipeline/configs.py
      - src/cbet_pipeline/datasets/__init__.py
      - src/cbet_pipeline/datasets/description.py
      - src/cbet_pipeline/distributed.py
      - src/cbet_pipeline/files.py
      - src/cbet_pipeline/fitting.py
      - src/cbet_pipeline/metrics.py
      - src/cbet_pipeline/pipelines/__init__.py
      - src/cbet_pipeline/precision.py
      - src/cbet_pipeline/processes.py
      - src/cbet_pipeline/progress.py
      - src/cbet_pipeline/seeding.py
    outs:
      - data/08_reporting/${item.dataset}/compare_visual/comparison.csv
      - data/08_reporting/${item.dataset}/compare_visual/comparison.md
      - data/08_reporting/${item.dataset}/compare_visual/comparison.png
    metrics:
      - data/08_reporting/${item.dataset}/compare_visual/compare_metrics.json
