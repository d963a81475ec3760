"""What the train stage hands to the catalog to log as an MLflow model: the policy and its name."""

from __future__ import annotations

from dataclasses import dataclass

from cbet_pipeline.policy.state import Policy
from cbet_pipeline.policy.visual import VisualPolicy


@dataclass(frozen=True)
class PolicyRegistration:
    """A trained policy and the MLflow model name to register it under (None: logged, not registered)."""

    policy: Policy | VisualPolicy
    registered_model_name: str | None
