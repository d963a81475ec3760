"""MLflow tracking by concern, below every library layer that logs or reads runs:

- `runs`: metrics into runs, parent and child runs, ending runs with a status.
- `liveness`: which process opened a run, and marking runs whose process is gone KILLED.
- `signals`: SIGTERM/SIGINT/SIGHUP end this process's runs as KILLED.
- `lineage`: the code's git commit and the inputs' DVC data versions on a run.
- `models`: a policy folder logged as an MLflow model, and MLflow URIs downloaded.

A run is tagged with the host and process that opened it, so that a run left RUNNING by a
process that is gone (SIGKILL, power loss) can be told from one still in progress:

    mlflow.set_tags(liveness.process_tags())
    liveness.mark_stale_runs_killed(experiment_id)
    with signals.EndRunsOnSignal(run_ids=[run_id]):      # runs end KILLED on a signal
        ...
"""
