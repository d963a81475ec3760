"""Running the comparison: a method's spec, and one training + evaluation per seed."""

from __future__ import annotations

import dataclasses
import json
import logging
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import fit_policy
from cbet_pipeline.models.training import TrainConfig
from cbet_pipeline.processes import die_with_parent, spawn_context

log = logging.getLogger(__name__)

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


