"""The paper's comparison (Table 3 and the labels ablation) as library calls.

Every method trains on the same tables and bins and is evaluated on the same saved goal
sets, once per seed. Each (method, seed) is one MLflow child run under one parent run for
the comparison; the summary table is rebuilt from the child runs' metrics, so what the
table says is what MLflow holds.

    spec = MethodSpec.from_params("cbet", params["methods"]["cbet"], params["common"])
    record = run_method_seed(spec, seed, steps, episodes, bin_centers, goal_sets, evaluate_config)
    table = summary_table(records)        # method, mean held-out score, 95% CI, ...
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import fit_policy
from cbet_pipeline.models.training import TrainConfig
from cbet_pipeline.processes import die_with_parent, spawn_context

log = logging.getLogger(__name__)

PARENT_TAG = "cbet.comparison"  # on the parent run: the comparison's id
METHOD_TAG, SEED_TAG = "cbet.method", "cbet.seed"
SUMMARY_METRICS = ("heldout_goal_score", "train_goal_score", "heldout_mode_entropy", "heldout_success_rate")


@dataclass(frozen=True)
class MethodSpec:
    """One method of the comparison: which network, its config, its goals and its training."""

    name: str
    architecture: str  # "cbet" or "gcbc"
    model: dict[str, Any]
    goal_rule: str
    optimization: dict[str, Any]
    description: str = ""
    temperature: float = 1.0

    @classmethod
    def from_params(cls, name: str, method: dict[str, Any], common: dict[str, Any]) -> MethodSpec:
        """A method block of parameters_compare.yml; its `optimization` overrides the common one."""
        optimization = {**common.get("optimization", {}), **method.get("optimization", {})}
        return cls(
            name=name,
            architecture=method.get("architecture", "cbet"),
            model={k: (list(v) if isinstance(v, tuple) else v) for k, v in method["model"].items()},
            goal_rule=method.get("goal_rule", "episode_end"),
            optimization=optimization,
            description=method.get("description", ""),
            temperature=float(method.get("temperature", 1.0)),
        )

    def train_config(self, seed: int) -> TrainConfig:
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in self.optimization.items()}
        return TrainConfig(**{**values, "seed": int(seed)})

    def params(self) -> dict[str, str]:
        """Flat MLflow params of the child run."""
        flat = {"method": self.name, "architecture": self.architecture, "goal_rule": self.goal_rule}
        flat.update({f"model.{k}": json.dumps(v) if isinstance(v, list) else str(v) for k, v in self.model.items()})
        flat.update({f"optimization.{k}": str(v) for k, v in self.optimization.items()})
        return flat


@dataclass
class SeedRecord:
    method: str
    seed: int
    metrics: dict[str, float]
    policy_dir: str | None = None
    video_paths: list[str] = field(default_factory=list)
    params: dict[str, str] = field(default_factory=dict)  # the method's settings as this seed ran them


def run_method_seed(
    task: DatasetDescription,
    spec: MethodSpec,
    seed: int,
    steps,
    episodes,
    bin_centers: np.ndarray,
    goal_sets: dict[str, GoalSet],
    evaluate_config: EvaluateConfig,
    policy_dir: str | Path | None = None,
    video_dir: str | Path | None = None,
) -> SeedRecord:
    """Train one method with one seed, save its policy, and evaluate it on the saved goal sets."""
    log.info("compare: %s, seed %d", spec.name, seed)
    fitted = fit_policy(
        steps, episodes, bin_centers, spec.model, spec.train_config(seed), goal_rule=spec.goal_rule,
        architecture=spec.architecture, temperature=spec.temperature,
    )  # fmt: skip
    policy = fitted.policy
    if policy_dir is not None:
        policy.save(policy_dir)
    config = dataclasses.replace(evaluate_config, seed=int(seed), unconditional_reference=False)
    goals = {k: g.last_frames(policy.goal_length) for k, g in goal_sets.items()}
    report = evaluate_goal_conditioned(policy, task, steps, episodes, config, video_dir, goal_sets=goals)
    final = fitted.result.history[-1] if fitted.result.history else {}
    metrics = {
        **report.metrics,
        "train_samples_per_s": fitted.result.samples_per_s,
        "train_wall_s": fitted.result.wall_s,
        **{f"final_{k}": v for k, v in final.items() if k not in ("epoch", "lr")},
    }
    videos = [str(p) for r in report.results.values() for p in r.video_paths]
    return SeedRecord(spec.name, int(seed), metrics, str(policy_dir) if policy_dir else None, videos,
                      {**spec.params(), "seed": str(seed), "evaluate.workers": str(evaluate_config.workers)})


def run_seeds(
    task: DatasetDescription,
    spec: MethodSpec,
    seeds: list[int],
    steps,
    episodes,
    bin_centers: np.ndarray,
    goal_sets: dict[str, GoalSet],
    evaluate_config: EvaluateConfig,
    run_dir: str | Path,
    parallel: int = 1,
    videos_for_first_seed: bool = True,
) -> list[SeedRecord]:
    """Every seed of one method; with `parallel` > 1, that many seeds at once in spawned
    processes, each with one thread and its simulators in-process. (Two single-thread
    trainings on 2 cores train about 1.4x faster than one two-thread training.)"""
    jobs = []
    for i, seed in enumerate(seeds):
        seed_dir = Path(run_dir) / f"seed{seed}"
        videos = seed_dir / "videos" if i == 0 and videos_for_first_seed and evaluate_config.videos else None
        jobs.append((spec, int(seed), seed_dir / "policy", videos))
    if parallel <= 1 or len(jobs) == 1:
        return [run_method_seed(task, s, seed, steps, episodes, bin_centers, goal_sets, evaluate_config, p, v)
                for s, seed, p, v in jobs]  # fmt: skip
    single = {**spec.optimization, "num_threads": 1}
    config = dataclasses.replace(evaluate_config, workers=1, num_threads=1)
    with ProcessPoolExecutor(
        min(parallel, len(jobs)), mp_context=spawn_context(), initializer=die_with_parent
    ) as pool:
        futures = [
            pool.submit(run_method_seed, task, dataclasses.replace(s, optimization=single), seed, steps, episodes,
                        bin_centers, goal_sets, config, p, v)
            for s, seed, p, v in jobs
        ]  # fmt: skip
        return [f.result() for f in futures]


# ------------------------------------------------------------------------ summary
def mean_ci95(values) -> tuple[float, float, float]:
    """(mean, low, high) of a Student-t 95% interval for the mean; a single value has no interval."""
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if len(x) == 1:
        return mean, float("nan"), float("nan")
    from scipy.stats import t

    half = float(t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return mean, mean - half, mean + half


def summary_table(records: list[SeedRecord], method_order: list[str] | None = None) -> pd.DataFrame:
    """One row per method: mean held-out score with its 95% CI, train-goal score, mode entropy."""
    methods = method_order or sorted({r.method for r in records})
    rows = []
    for method in methods:
        mine = [r for r in records if r.method == method]
        if not mine:
            continue
        mean, low, high = mean_ci95([r.metrics.get("heldout_goal_score") for r in mine])
        rows.append({
            "method": method,
            "seeds": len(mine),
            "heldout_goal_score": mean,
            "ci95_low": low,
            "ci95_high": high,
            "train_goal_score": mean_ci95([r.metrics.get("train_goal_score") for r in mine])[0],
            "heldout_mode_entropy": mean_ci95([r.metrics.get("heldout_mode_entropy") for r in mine])[0],
            "heldout_success_rate": mean_ci95([r.metrics.get("heldout_success_rate") for r in mine])[0],
            "per_seed_heldout": " ".join(f"{r.metrics.get('heldout_goal_score', float('nan')):.3f}"
                                         for r in sorted(mine, key=lambda r: r.seed)),
        })  # fmt: skip
    return pd.DataFrame(rows)


def table_markdown(table: pd.DataFrame) -> str:
    header = "| method | seeds | held-out score (mean) | 95% CI | train-goal score | mode entropy (bits) | per seed |"
    lines = [header, "|---|---|---|---|---|---|---|"]
    for r in table.itertuples(index=False):
        ci = "n/a" if math.isnan(r.ci95_low) else f"[{r.ci95_low:.3f}, {r.ci95_high:.3f}]"
        lines.append(f"| {r.method} | {r.seeds} | {r.heldout_goal_score:.3f} | {ci} | {r.train_goal_score:.3f} | "
                     f"{r.heldout_mode_entropy:.2f} | {r.per_seed_heldout} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def plot_comparison(table: pd.DataFrame):
    """Bars of the mean held-out goal score with 95% intervals, train-goal score beside them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(1.6 * max(len(table), 3) + 1.5, 3.8))
    x = np.arange(len(table))
    mean = table["heldout_goal_score"].to_numpy()
    low = np.nan_to_num(mean - table["ci95_low"].to_numpy())
    high = np.nan_to_num(table["ci95_high"].to_numpy() - mean)
    ax.bar(x - 0.2, mean, 0.4, yerr=[low, high], capsize=4, label="held-out goals (95% CI over seeds)")
    ax.bar(x + 0.2, table["train_goal_score"], 0.4, color="0.7", label="training goals")
    ax.set_xticks(x, table["method"], rotation=15)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("goal score")
    ax.set_title("block push: goal-conditioned score per method")
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig


# ------------------------------------------------------------------------ MLflow
def comparison_id(common: dict[str, Any], data_fingerprint: str, goal_sets: dict[str, GoalSet]) -> str:
    """Identifies one comparison: its shared settings, its data and its goal sets."""
    blob = json.dumps({"common": common, "data": data_fingerprint,
                       "goals": {k: g.episode_name for k, g in goal_sets.items()}}, sort_keys=True, default=str)  # fmt: skip
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def parent_run(client, experiment_id: str, cid: str, params: dict[str, str] | None = None) -> str:
    """The parent run of comparison `cid`, created on first use (every method stage shares it)."""
    found = client.search_runs([experiment_id], filter_string=f"tags.`{PARENT_TAG}` = '{cid}'",
                               order_by=["attributes.start_time ASC"], max_results=1)  # fmt: skip
    if found:
        return found[0].info.run_id
    run = client.create_run(experiment_id, run_name=f"compare-{cid}", tags={PARENT_TAG: cid})
    for k, v in (params or {}).items():
        client.log_param(run.info.run_id, k, str(v)[:500])
    client.set_terminated(run.info.run_id)
    return run.info.run_id


def log_child_run(client, experiment_id: str, parent_id: str, spec: MethodSpec, record: SeedRecord) -> str:
    """One child run per (method, seed): the method's params, every metric, its videos and policy."""
    run = client.create_run(
        experiment_id, run_name=f"{spec.name}-seed{record.seed}",
        tags={"mlflow.parentRunId": parent_id, METHOD_TAG: spec.name, SEED_TAG: str(record.seed)},
    )  # fmt: skip
    run_id = run.info.run_id
    for k, v in (record.params or {**spec.params(), "seed": str(record.seed)}).items():
        client.log_param(run_id, k, v[:500])
    for k, v in record.metrics.items():
        if v is not None and not math.isnan(float(v)):
            client.log_metric(run_id, k, float(v))
    for path in record.video_paths:  # <video_dir>/<goal set>/<rollout>.mp4 -> videos/<goal set>/
        client.log_artifact(run_id, path, artifact_path=f"videos/{Path(path).parent.name}")
    if record.policy_dir:
        client.log_artifacts(run_id, record.policy_dir, artifact_path="policy")
    client.set_terminated(run_id)
    return run_id


def records_from_child_runs(client, experiment_id: str, parent_id: str) -> list[SeedRecord]:
    """The latest child run per (method, seed) of a parent, as records: what the table is built from."""
    runs = client.search_runs([experiment_id], filter_string=f"tags.`mlflow.parentRunId` = '{parent_id}'",
                              order_by=["attributes.start_time DESC"], max_results=5000)  # fmt: skip
    latest: dict[tuple[str, int], SeedRecord] = {}
    for run in runs:
        key = (run.data.tags.get(METHOD_TAG, ""), int(run.data.tags.get(SEED_TAG, -1)))
        if key not in latest:
            latest[key] = SeedRecord(key[0], key[1], dict(run.data.metrics))
    return sorted(latest.values(), key=lambda r: (r.method, r.seed))
