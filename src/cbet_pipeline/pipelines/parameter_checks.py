"""Every parameter block a run reads, built into its typed configs before the first node runs.

A node builds its configs when it starts, so a nonsense value in a later node's block would
be found only after the earlier nodes had replaced their outputs (and `epochs: -1` trained
nothing and saved that over the trained policy). `ParameterCheckHooks` builds the configs of
every block the pipeline reads, the way its nodes build them, and fails the run first."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from kedro.framework.hooks import hook_impl
from kedro.pipeline import Pipeline

from cbet_pipeline.encoders.byol import BYOLConfig, BYOLTrainConfig
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig
from cbet_pipeline.evaluation.run import EvaluateConfig
from cbet_pipeline.models.bins import BinsConfig
from cbet_pipeline.pipelines import config_from_params
from cbet_pipeline.pipelines.ingest.nodes import ingest_config
from cbet_pipeline.pipelines.train.config import TrainStageConfig, VisualTrainStageConfig


class ParameterError(ValueError):
    """A parameter block that its stage would refuse; the message names the block."""


def _encode(params: dict[str, Any], _: Callable[[str], Any]) -> None:
    config_from_params(BYOLConfig, params["byol"])
    config_from_params(BYOLTrainConfig, params["training"])
    config_from_params(DiagnosticConfig, params["diagnostic"])


# block name -> check(block's parameters, the namespace's other blocks by name); the collect
# and compare stages check their whole block in their first node, before any work.
BLOCK_CHECKS: dict[str, Callable[[dict[str, Any], Callable[[str], Any]], None]] = {
    "ingest": lambda params, _: ingest_config(params, ()),
    "bins": lambda params, _: config_from_params(BinsConfig, params),
    "encode": _encode,
    "train": lambda params, _: TrainStageConfig.from_params(params),
    "train_visual": lambda params, block: VisualTrainStageConfig.from_params(block("train"), params),
    "evaluate": lambda params, _: config_from_params(EvaluateConfig, params),
    "evaluate_visual": lambda params, _: config_from_params(EvaluateConfig, params),
}


def check_pipeline_parameters(pipeline: Pipeline, load: Callable[[str], Any]) -> None:
    """Build the configs of every `params:<namespace>.<block>` the pipeline reads; raise
    ParameterError naming the block and the problem. `load(name)` gives a catalog entry."""
    for name in sorted(n for n in pipeline.inputs() if n.startswith("params:")):
        key = name.removeprefix("params:")
        namespace, _, block = key.rpartition(".")
        check = BLOCK_CHECKS.get(block)
        if check is None:
            continue
        prefix = f"params:{namespace}." if namespace else "params:"
        try:
            check(load(name), lambda other, prefix=prefix: load(prefix + other))
        except (ValueError, TypeError, KeyError) as err:
            raise ParameterError(f"parameters {key}: {err}; nothing was run") from err


class ParameterCheckHooks:
    # tryfirst: before kedro-mlflow opens a run for a pipeline that will not run
    @hook_impl(tryfirst=True)
    def before_pipeline_run(self, run_params: dict[str, Any], pipeline: Pipeline, catalog: Any) -> None:
        check_pipeline_parameters(pipeline, catalog.load)
