"""The comparison in MLflow: one parent run per comparison, one child run per (method, seed);
the summary is rebuilt from the children. The MLflow calls themselves live in `tracking`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mlflow.artifacts import download_artifacts
from mlflow.entities import Run
from mlflow.tracking import MlflowClient

from cbet_pipeline.comparison.methods import MethodSpec, SeedRecord
from cbet_pipeline.tracking.runs import child_runs, find_or_create_parent_run, log_child_run, param_value

PARENT_TAG = "cbet.comparison"  # on the parent run: the comparison's id
METHOD_TAG, SEED_TAG = "cbet.method", "cbet.seed"


def parent_run(
    client: MlflowClient, experiment_id: str, cid: str, params: dict[str, Any] | None = None
) -> str:
    """The parent run of comparison `cid`, created on first use (every method stage shares it)."""
    return find_or_create_parent_run(client, experiment_id, PARENT_TAG, cid, f"compare-{cid}", params)


def log_seed_run(
    client: MlflowClient, experiment_id: str, parent_id: str, spec: MethodSpec, record: SeedRecord
) -> str:
    """One child run per (method, seed): the method's params, every metric, its videos and policy."""
    return log_child_run(
        client, experiment_id, parent_id, f"{spec.name}-seed{record.seed}",
        tags={METHOD_TAG: spec.name, SEED_TAG: str(record.seed)},
        params=record.params or {**spec.params(), "seed": str(record.seed)},
        metrics=record.metrics,
        # <video_dir>/<goal set>/<rollout>.mp4 -> videos/<goal set>/
        files=[(path, f"videos/{Path(path).parent.name}") for path in record.video_paths],
        folders=[(record.policy_dir, "policy")] if record.policy_dir else [],
        history=record.history,
    )  # fmt: skip


def latest_child_runs(client: MlflowClient, experiment_id: str, parent_id: str) -> dict[tuple[str, int], Run]:
    """The latest child run per (method, seed) of a parent: a seed run again supersedes itself."""
    latest: dict[tuple[str, int], Run] = {}
    for run in child_runs(client, experiment_id, parent_id):  # newest first
        latest.setdefault((run.data.tags.get(METHOD_TAG, ""), int(run.data.tags.get(SEED_TAG, -1))), run)
    return latest


def records_from_child_runs(client: MlflowClient, experiment_id: str, parent_id: str) -> list[SeedRecord]:
    """The latest child run per (method, seed) of a parent, as records: what the table is built from."""
    latest = latest_child_runs(client, experiment_id, parent_id)
    return [
        SeedRecord(method, seed, dict(latest[method, seed].data.metrics)) for method, seed in sorted(latest)
    ]


def reusable_records(client: MlflowClient, experiment_id: str, parent_id: str, spec: MethodSpec, seeds: list[int],
                     seed_dirs: dict[int, Path]) -> dict[int, tuple[str, SeedRecord]]:  # fmt: skip
    """The seeds of `spec` whose latest child run of this comparison ran with exactly `spec`'s
    settings, as (run id, record), their artifacts (policy, videos) downloaded into `seed_dirs`: a
    comparison given more seeds, or stopped part-way, trains only what it lacks. (The id covers
    the shared settings and the data; the method's own are matched here, param by param.)"""
    latest = latest_child_runs(client, experiment_id, parent_id)
    found = {}
    for seed in seeds:
        run = latest.get((spec.name, int(seed)))
        wanted = {**spec.params(), "seed": str(seed)}
        if run is None or any(run.data.params.get(k) != param_value(v) for k, v in wanted.items()):
            continue
        seed_dirs[seed].mkdir(parents=True, exist_ok=True)
        download_artifacts(
            run_id=run.info.run_id, dst_path=str(seed_dirs[seed]), tracking_uri=client.tracking_uri
        )
        policy = seed_dirs[seed] / "policy"
        record = SeedRecord(spec.name, int(seed), dict(run.data.metrics), str(policy) if policy.is_dir() else None,
                            params=dict(run.data.params))  # fmt: skip
        found[seed] = (run.info.run_id, record)
    return found
