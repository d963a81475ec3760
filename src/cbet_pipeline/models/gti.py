"""Generalization Through Imitation, stage 1 (GTI, Mandlekar et al. 2020), as the C-BeT authors
ran it as a baseline (their answer in jeffacce/play-to-policy issue #2): a conditional VAE goal
network and a transformer low-level policy conditioned on the goal network's latent code.

Goal network: q(z | s_t, s_t+H) encodes where the play went H steps after t; the decoder
p(s_t+H | s_t, z) reconstructs that frame (mean squared error); the prior is N(0, I); latent 16
and H = 10 as robomimic's goal-learning defaults. Its KL weight of 1 collapses the posterior on
low-dimensional states: on the toy reacher (`python -m studies.toy_reacher --architecture gti
--model '{"kl_weight": 1.0}' --seeds 0 1`) the KL fell to 4e-4 nats and the policy scored its
goal-removed 0.8 and 0.6 of 2; 1e-2 gave 2.0 and 1.7, 1e-3 and 1e-4 2.0 and 2.0 (KL 6 and 22
nats), hence 1e-4. Low level: our GPT trunk (`cbet.CBeT` with a
continuous head) over the observation window with z beside every token, regressing the action.
The code it is trained on is a posterior sample, detached: the goal network learns from its
ELBO alone, as GTI trains its two networks apart.

At rollout the target frame s_g takes s_t+H's place: z_g is the posterior mean of
q(z | s_t, s_g). An evaluation goal lies far beyond H steps, so z_g can be a code the posterior
never produced in training; the reconstruction error and KL are logged to see that. Without a
goal (the goal-removed reference) z is the prior's mean, 0.

Stage 2 of GTI (retraining on the stage-1 policy's own rollouts) is not built.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F

from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.goal_reaching import mlp
from cbet_pipeline.models.plans import gaussian_sample, kl_divergence


@dataclass
class GTIConfig:
    """Saved beside the weights."""

    obs_dim: int
    action_dim: int
    window: int = 10  # the low level's observation tokens
    goal_length: int = 1  # the target frame (its last frame is read)
    subgoal_horizon: int = 10  # H: the goal network encodes s_t+H (robomimic's HBC default)
    latent_dim: int = 16
    kl_weight: float = 1e-4  # robomimic's 1 collapses the posterior here (module docstring)
    vae_hidden: int = 400
    vae_layers: int = 2
    n_layer: int = 4
    n_head: int = 4
    n_embd: int = 72
    dropout: float = 0.1
    action_loss_scale: float = 1e5  # as C-BeT's offset loss scale on the same dataset
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.conditioning != "goal":
            raise ValueError("GTI is goal-conditioned by definition")
        if self.subgoal_horizon < 1 or self.latent_dim < 1:
            raise ValueError("subgoal_horizon and latent_dim must be at least 1")
        if not self.kl_weight >= 0.0:
            raise ValueError(f"kl_weight must be >= 0, got {self.kl_weight}")

    def low_level(self) -> CBeTConfig:
        """The transformer's config: C-BeT's trunk, z as a label beside every token, continuous head."""
        return CBeTConfig(obs_dim=self.obs_dim, action_dim=self.action_dim, window=self.window, goal_length=0,
                          conditioning="label", label_dim=self.latent_dim, n_layer=self.n_layer,
                          n_head=self.n_head, n_embd=self.n_embd, dropout=self.dropout,
                          offset_loss_scale=self.action_loss_scale, action_head="continuous",
                          obs_keep=self.obs_keep)  # fmt: skip

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> GTIConfig:
        return cls(**data)


class GTI(nn.Module):
    # The sampler adds, per window, the frame `subgoal_horizon` steps after its last step.
    future_frame_field = "subgoal_horizon"

    def __init__(self, config: GTIConfig):
        super().__init__()
        self.config = config
        d, z = config.obs_dim, config.latent_dim
        # q: (s_t, s_t+H) -> mean, log variance; p: (s_t, z) -> s_t+H
        self.encoder = mlp(2 * d, config.vae_hidden, config.vae_layers, 2 * z)
        self.decoder = mlp(d + z, config.vae_hidden, config.vae_layers, d)
        self.policy = CBeT(config.low_level())

    def posterior(self, current: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """current, target [B, D] -> mean, log variance [B, Z] of q(z | s_t, s_target)."""
        mean, log_var = self.encoder(torch.cat([current, target], dim=-1)).chunk(2, dim=-1)
        return mean, log_var.clamp(-10.0, 10.0)

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        if batch.future_goal is None:
            raise ValueError(
                "GTI trains on the frame H steps after each window: a sampler with future_offset"
            )
        c = self.config
        current, future = batch.obs[:, -1], batch.future_goal[:, 0]
        mean, log_var = self.posterior(current, future)
        z = gaussian_sample(mean, log_var)
        reconstruction = F.mse_loss(self.decoder(torch.cat([current, z], dim=-1)), future)
        kl = kl_divergence(mean, log_var).mean()
        _, actions = self.policy(batch.obs, None, z.detach())
        action_loss = F.mse_loss(actions, batch.actions)
        return {
            "loss": reconstruction + c.kl_weight * kl + c.action_loss_scale * action_loss,
            "reconstruction": reconstruction.detach(),
            "kl": kl.detach(),
            "action_loss": action_loss.detach(),
            "action_error": (actions[:, -1].detach() - batch.actions[:, -1]).norm(dim=-1).mean(),
        }

    @torch.no_grad()
    def act(
        self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None
    ) -> torch.Tensor:
        """The low level's action for the last token, conditioned on the target frame's code."""
        if goal is None:
            z = torch.zeros(obs.shape[0], self.config.latent_dim)
        else:
            z, _ = self.posterior(obs[:, -1], goal[:, -1])
        _, action = self.policy.forward_last(obs, None, z)
        return action
