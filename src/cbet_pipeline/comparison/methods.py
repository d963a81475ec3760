"""Running the comparison: a method's spec, and one training + evaluation per seed."""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.encoders.features import VisualEncoder
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import TrainingRecipe
from cbet_pipeline.models.training import TrainConfig
from cbet_pipeline.policy import VisualPolicy
from cbet_pipeline.processes import die_with_parent, spawn_context

log = logging.getLogger(__name__)

# Keys of a method block that describe it rather than train it: its description and the
# paper's figure for it (shown beside the measured one in the comparison table).
NOT_RECIPE_KEYS = ("description", "paper_score")


@dataclass(frozen=True)
class MethodSpec:
    """One method of the comparison: its name and its training recipe (the train recipe with
    the comparison's overrides)."""

    name: str
    recipe: TrainingRecipe
    description: str = ""

    @classmethod
    def from_params(
        cls, name: str, method: dict[str, Any], base: TrainingRecipe, common: dict[str, Any]
    ) -> MethodSpec:
        """A method block of parameters_compare.yml: `base` with `common.optimization` and
        `common.model` (kept by the methods whose architecture extends the base's), then the
        method's own recipe keys, applied."""
        overrides = {k: v for k, v in method.items() if k not in NOT_RECIPE_KEYS}
        shared = {"optimization": common.get("optimization", {}), "model": common.get("model", {})}
        recipe = base.overridden(shared).overridden(overrides)
        return cls(name=name, recipe=recipe, description=method.get("description", ""))

    architecture = property(lambda self: self.recipe.architecture)
    model = property(lambda self: self.recipe.model)
    goal_rule = property(lambda self: self.recipe.goal_rule)
    temperature = property(lambda self: self.recipe.temperature)

    @property
    def optimization(self) -> dict[str, Any]:
        """The optimisation settings; the seed is each run's own."""
        return {k: v for k, v in self.recipe.optimization.items() if k != "seed"}

    def for_dataset(self, task: DatasetDescription) -> MethodSpec:
        """The method with what its recipe reads from the dataset's description (`TrainingRecipe.for_dataset`)."""
        return dataclasses.replace(self, recipe=self.recipe.for_dataset(task))

    def train_config(self, seed: int) -> TrainConfig:
        return self.recipe.train_config(seed=int(seed))

    def as_run(self, parallel: int) -> MethodSpec:
        """The spec as `run_seeds` trains it: one thread per seed when seeds run side by side."""
        return self.with_threads(1) if parallel > 1 else self

    def with_threads(self, threads: int) -> MethodSpec:
        """The same method trained with `threads` torch threads (seeds run side by side)."""
        recipe = dataclasses.replace(
            self.recipe, optimization={**self.recipe.optimization, "num_threads": threads}
        )
        return dataclasses.replace(self, recipe=recipe)

    def params(self) -> dict[str, str]:
        """Flat MLflow params of the child run."""
        flat = {
            "method": self.name,
            "architecture": self.architecture,
            "goal_rule": self.goal_rule,
            "temperature": str(self.temperature),
        }
        flat.update(
            {f"model.{k}": json.dumps(v) if isinstance(v, list) else str(v) for k, v in self.model.items()}
        )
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
    history: list[dict] = field(default_factory=list)  # per epoch: the loss curves and weight statistics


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
    observations: Any = None,
    encoder: VisualEncoder | None = None,
) -> SeedRecord:
    """Train one method with one seed, save its policy, and evaluate it on the saved goal sets.

    With `observations` (the encoded camera frames of every step) and their `encoder`, the
    method learns from those instead of the states and is rolled out as a visual policy, its
    goals the encoded goal frames."""
    log.info("compare: %s, seed %d%s", spec.name, seed, " (camera features)" if encoder is not None else "")
    fitted = spec.recipe.fit(steps, episodes, bin_centers, seed=seed, observations=observations)
    policy = fitted.policy if encoder is None else VisualPolicy(fitted.policy, encoder)
    if policy_dir is not None:
        policy.save(policy_dir)
    config = dataclasses.replace(
        evaluate_config, seed=int(seed), unconditional_reference=False, scripted_reference=False
    )
    goals = {k: g.last_frames(policy.goal_length) for k, g in goal_sets.items()}
    report = evaluate_goal_conditioned(policy, task, steps, episodes, config, video_dir, goal_sets=goals,
                                       observations=observations)  # fmt: skip
    trained = fitted.metrics()  # the comparison's names for them, as its MLflow runs have them
    metrics = {
        **report.metrics,
        "train_samples_per_s": trained.pop("samples_per_s"),
        "train_wall_s": trained.pop("wall_s"),
        **{f"final_{k}": v for k, v in trained.items() if k not in ("lr", "resumed_from_epoch")},
    }
    videos = [str(p) for r in report.results.values() for p in r.video_paths]
    return SeedRecord(
        spec.name,
        int(seed),
        metrics,
        str(policy_dir) if policy_dir else None,
        videos,
        {**spec.params(), "seed": str(seed), "evaluate.workers": str(evaluate_config.workers)},
        list(fitted.result.history),
    )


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
    observations: Any = None,
    encoder: VisualEncoder | None = None,
    on_record: Callable[[SeedRecord], None] | None = None,
) -> list[SeedRecord]:
    """Every seed of one method, in `seeds`' order; with `parallel` > 1, that many seeds at once
    in spawned processes, each with one thread and its simulators in-process, even when one seed
    is left (so a resumed comparison trains its seeds as the first run did). Two single-thread
    trainings on 2 cores train about 1.4x faster than one two-thread training. `on_record` gets
    each seed's record as soon as it is done (where the comparison logs it, so a run stopped
    part-way keeps its finished seeds)."""
    on_record = on_record or (lambda record: None)
    jobs = []
    for i, seed in enumerate(seeds):
        seed_dir = Path(run_dir) / f"seed{seed}"
        videos = seed_dir / "videos" if i == 0 and videos_for_first_seed and evaluate_config.videos else None
        jobs.append((spec, int(seed), seed_dir / "policy", videos))
    if parallel <= 1:
        records = []
        for s, seed, p, v in jobs:
            records.append(run_method_seed(task, s, seed, steps, episodes, bin_centers, goal_sets, evaluate_config,
                                           p, v, observations, encoder))  # fmt: skip
            on_record(records[-1])
        return records
    config = dataclasses.replace(evaluate_config, workers=1, num_threads=1)
    with ProcessPoolExecutor(
        min(parallel, len(jobs)), mp_context=spawn_context(), initializer=die_with_parent
    ) as pool:
        futures = [
            pool.submit(run_method_seed, task, s.as_run(parallel), seed, steps, episodes,
                        bin_centers, goal_sets, config, p, v, observations, encoder)
            for s, seed, p, v in jobs
        ]  # fmt: skip
        for future in as_completed(futures):
            on_record(future.result())
        return [f.result() for f in futures]
