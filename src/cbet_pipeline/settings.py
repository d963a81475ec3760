"""Kedro project settings."""

from kedro.config import OmegaConfigLoader

from cbet_pipeline.hooks import MlflowRunHooks
from cbet_pipeline.pipelines.parameter_checks import ParameterCheckHooks

# kedro-mlflow's own hook registers itself through its entry point; ours run after it, except
# the parameter check, which runs before any of them
HOOKS = (ParameterCheckHooks(), MlflowRunHooks())
# kedro-viz's own hooks collect dataset statistics into .viz/ on every `kedro run`
DISABLE_HOOKS_FOR_PLUGINS = ("kedro-viz",)

CONFIG_LOADER_CLASS = OmegaConfigLoader
CONFIG_LOADER_ARGS = {
    "base_env": "base",
    "default_run_env": "local",
    "config_patterns": {"mlflow": ["mlflow*", "mlflow*/**"]},
    # an environment overrides single keys of a stage's parameters, not the whole block
    "merge_strategy": {"parameters": "soft"},
}
