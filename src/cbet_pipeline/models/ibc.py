"""Conditional implicit behaviour cloning (C-IBC; IBC by Florence et al. 2021, reference code
google-research/ibc, whose block-pushing env ours follows), conditioned on a goal frame.

An energy model scores (observation window, goal, action): a pre-activation ResNet MLP whose
output is a logit, higher for better actions. It trains by InfoNCE: the recorded action
against `counter_examples` actions drawn uniformly in the normalised action box (the data's
range widened by `box_margin` on each side, mapped to [-1, 1]). It acts by the derivative-free
optimiser: `inference_samples` uniform candidates, `inference_iterations` rounds of resampling
in proportion to softmax(logit) with Gaussian noise that halves each round, then the argmax of
the logit. Sampling outside the box, or taking the argmin of what is a logit, gives random
actions: both are in this file once.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F

from cbet_pipeline.models.goal_reaching import ActionBox, action_range
from cbet_pipeline.models.training_data import TrainingData

# Candidate rows scored at once by the optimiser (envs x samples): their activations stay in cache
# (1,024 samples x 100 block-push envs: 35 env steps/s at 2^14 rows, 25 at 2^16, 28 at 2^12).
INFERENCE_CHUNK_ROWS = 1 << 14


@dataclass
class IBCConfig:
    obs_dim: int
    action_dim: int
    window: int = 2  # IBC's observation history on block push
    goal_length: int = 1
    width: int = 128
    depth: int = 8  # dense layers in residual pairs
    dropout: float = 0.0
    counter_examples: int = 256
    inference_samples: int = 16384
    inference_iterations: int = 3
    inference_noise: float = 0.33  # in the normalised box, halved after each round
    box_margin: float = 0.05
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    action_low: list[float] | None = None  # measured on the training split (`fitted_to`)
    action_high: list[float] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.depth < 2 or self.depth % 2:
            raise ValueError(
                f"depth counts dense layers in residual pairs: an even number >= 2, got {self.depth}"
            )
        if self.counter_examples < 1 or self.inference_samples < 1 or self.inference_iterations < 0:
            raise ValueError("counter_examples and inference_samples must be >= 1, inference_iterations >= 0")
        if self.conditioning != "goal":
            raise ValueError("C-IBC is goal-conditioned by definition")

    def fitted_to(self, data: TrainingData, mean_episode_length: float) -> IBCConfig:
        low, high = action_range(data)
        return dataclasses.replace(self, action_low=low, action_high=high)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> IBCConfig:
        return cls(**data)


class ResidualPair(nn.Module):
    """Two pre-activation dense layers and a skip: x + W2 relu(W1 relu(x))."""

    def __init__(self, width: int, dropout: float):
        super().__init__()
        self.first, self.second = nn.Linear(width, width), nn.Linear(width, width)
        self.dropout = nn.Dropout(dropout)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.second(self.dropout(F.relu(self.first(self.dropout(F.relu(x))))))


class IBC(nn.Module):
    def __init__(self, config: IBCConfig):
        super().__init__()
        if config.action_low is None or config.action_high is None:
            raise ValueError("IBC needs its action box: build it from `config.fitted_to(data)`")
        self.config = config
        self.box = ActionBox.of(config.action_low, config.action_high, config.box_margin)
        context = (config.window + config.goal_length) * config.obs_dim
        # The first dense layer on [context, action], split in two so that the context's part
        # is computed once per sample rather than once per candidate action.
        self.context_in = nn.Linear(context, config.width)
        self.action_in = nn.Linear(config.action_dim, config.width, bias=False)
        self.blocks = nn.Sequential(
            *[ResidualPair(config.width, config.dropout) for _ in range(config.depth // 2)]
        )
        self.out = nn.Linear(config.width, 1)

    def context(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """[B, width]: the first layer's share of the observation window and goal."""
        return self.context_in(torch.cat([obs.flatten(1), goal.flatten(1)], dim=-1))

    def logits(self, context: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """context [B, width], normalised actions [B, K, A] -> logits [B, K]."""
        x = context[:, None, :] + self.action_in(actions)
        return self.out(F.relu(self.blocks(x))).squeeze(-1)

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        """InfoNCE: the recorded action (index 0) against uniform counter-examples."""
        positive = self.box.normalise(batch.actions[:, -1])[:, None, :]
        negatives = torch.rand(len(positive), self.config.counter_examples, self.config.action_dim) * 2 - 1
        logits = self.logits(self.context(batch.obs, batch.goal), torch.cat([positive, negatives], dim=1))
        target = torch.zeros(len(logits), dtype=torch.long)
        loss = F.cross_entropy(logits, target)
        return {
            "loss": loss,
            "info_nce": loss.detach(),
            "positive_ranked_first": (logits.argmax(dim=-1) == 0).float().mean(),
        }

    @torch.no_grad()
    def act(
        self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None
    ) -> torch.Tensor:
        """The derivative-free optimiser, batched over environments."""
        if goal is None:  # the goal-removed reference: the goal the normalised data averages to
            goal = torch.zeros(obs.shape[0], self.config.goal_length, obs.shape[-1])
        context = self.context(obs, goal)
        per_chunk = max(1, INFERENCE_CHUNK_ROWS // self.config.inference_samples)
        actions = [
            self._optimise(context[i : i + per_chunk], generator) for i in range(0, len(context), per_chunk)
        ]
        return self.box.unnormalise(torch.cat(actions))

    def _optimise(self, context: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
        c = self.config
        n, samples = len(context), c.inference_samples
        candidates = torch.rand(n, samples, c.action_dim, generator=generator) * 2 - 1
        noise = c.inference_noise
        rows = torch.arange(n)[:, None]
        for _ in range(c.inference_iterations):
            probs = torch.softmax(self.logits(context, candidates), dim=-1)
            chosen = torch.multinomial(probs, samples, replacement=True, generator=generator)
            jitter = torch.randn(candidates.shape, generator=generator) * noise
            candidates = (candidates[rows, chosen] + jitter).clamp(-1.0, 1.0)
            noise *= 0.5
        best = self.logits(context, candidates).argmax(dim=-1)
        return candidates[torch.arange(n), best]
