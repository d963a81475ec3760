"""Conditional Behavior Transformer: a GPT over [goal tokens | observation tokens] that
predicts, for every observation token, a distribution over k-means action bins and a
continuous offset per bin (BeT), trained with focal loss plus a scaled offset MSE.

The same trunk gives the paper's variants by configuration: `conditioning="none"` is BeT,
`"label"` concatenates a one-hot label to every token, and `action_head="continuous"` is the
unimodal C-BeT (one action per token, MSE, no bins; the Decision-Transformer-like baseline).

The file reads top to bottom like minGPT's: config, attention, block, model, loss, sampling.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Literal

import torch
import torch.nn as nn
import torch.nn.functional as F

from cbet_pipeline.data.windows import keep_mask, nearest_bin

Conditioning = Literal["goal", "none", "label"]
ActionHead = Literal["bins", "continuous"]


@dataclass
class CBeTConfig:
    """Everything needed to rebuild the network; saved beside the weights as JSON."""

    obs_dim: int
    action_dim: int
    n_bins: int = 24
    window: int = 5  # T: current observation tokens
    goal_length: int = 3  # G: goal tokens prepended before the window
    conditioning: Conditioning = "goal"  # "none" is BeT; "label" concatenates a label to every token
    label_dim: int = 0
    n_layer: int = 4
    n_head: int = 4
    n_embd: int = 72
    dropout: float = 0.1  # embedding, residual and MLP dropout (paper table)
    # Dropout on attention weights. The authors' minGPT also drops attention weights; on the
    # CPU that forces SDPA off its fused kernel and triples attention time, so it is off by
    # default here. Set it to `dropout` to match their regularisation exactly.
    attn_dropout: float = 0.0
    focal_gamma: float = 2.0
    offset_loss_scale: float = (
        1e5  # block-push actions are tiny (the authors use 1e5); also scales the continuous MSE
    )
    action_head: ActionHead = "bins"  # "continuous": unimodal, one action per token, MSE
    # Dimensions kept in the policy input; the rest are zeroed after normalisation.
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    # Std of Gaussian noise added to the kept input dimensions while training (normalised
    # units). High-dimensional inputs such as camera embeddings let the trunk memorise each
    # training frame's action; noise makes near-identical frames indistinguishable again.
    input_noise: float = 0.0
    # Fraction of training batches shown without their goal tokens. Then the "goal removed"
    # reference is a trained unconditional policy (BeT within the same weights), not an input
    # the model never saw: it shows what the goal adds, not how a model fails off its inputs.
    goal_dropout: float = 0.0
    # Dimensions the trunk sees at the window's last step only, zeroed at the earlier steps:
    # proprioception whose history predicts the action (the fork's speed: the throttle follows
    # from two speeds, a copycat), while its current value still tells the state.
    latest_only: list[int] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.n_embd % self.n_head:
            raise ValueError(f"n_embd ({self.n_embd}) must be a multiple of n_head ({self.n_head})")
        if self.conditioning == "label" and self.label_dim <= 0:
            raise ValueError("label conditioning needs label_dim > 0")
        if self.conditioning not in ("goal", "none", "label"):
            raise ValueError(f"unknown conditioning {self.conditioning!r}")
        if self.action_head not in ("bins", "continuous"):
            raise ValueError(f"unknown action_head {self.action_head!r}")
        if not self.input_noise >= 0.0:
            raise ValueError(f"input_noise must be >= 0, got {self.input_noise}")
        if not 0.0 <= self.goal_dropout < 1.0:
            raise ValueError(f"goal_dropout must be in [0, 1), got {self.goal_dropout}")

    @property
    def goal_tokens(self) -> int:
        return self.goal_length if self.conditioning == "goal" else 0

    @property
    def input_dim(self) -> int:
        return self.obs_dim + (self.label_dim if self.conditioning == "label" else 0)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> CBeTConfig:
        return cls(**data)


class Dropout(nn.Module):
    """Inverted dropout with masks drawn as 16-bit lanes of 64-bit random words.

    Same semantics as `nn.Dropout` (keep probability 1 - p to within 2^-16, scale 1/(1-p),
    fresh masks from torch's generator on every call), but about 3x faster on the CPU, where
    `bernoulli_` costs more than the rest of this small network's layers.
    """

    def __init__(self, p: float):
        super().__init__()
        if not 0.0 <= p < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {p}")
        self.p = p
        self._threshold = -32768 + round(p * 65536)  # int16 lanes >= threshold are kept

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        n = x.numel()
        words = torch.empty((n + 3) // 4, dtype=torch.int64, device=x.device).random_()
        keep = words.view(torch.int16)[:n].view(x.shape) >= self._threshold
        return x * keep.to(x.dtype).mul_(1.0 / (1.0 - self.p))  # a float mask: cheaper backward


class CausalSelfAttention(nn.Module):
    def __init__(self, config: CBeTConfig):
        super().__init__()
        self.n_head = config.n_head
        self.qkv = nn.Linear(config.n_embd, 3 * config.n_embd)
        self.proj = nn.Linear(config.n_embd, config.n_embd)
        self.attn_dropout = config.attn_dropout
        self.resid_dropout = Dropout(config.dropout)

    def forward(self, x: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        """[B, L, C] -> [B, L, C]; `last_only`: only the last position's output [B, 1, C]
        (its query attends to every key, which is what the causal mask gives the last row)."""
        B, L, C = x.shape
        q, k, v = self.qkv(x).view(B, L, 3, self.n_head, C // self.n_head).permute(2, 0, 3, 1, 4)
        if last_only:
            q = q[:, :, -1:]
        y = F.scaled_dot_product_attention(
            q, k, v, is_causal=not last_only, dropout_p=self.attn_dropout if self.training else 0.0
        )
        y = y.transpose(1, 2).reshape(B, q.shape[2], C)
        return self.resid_dropout(self.proj(y))


class Block(nn.Module):
    def __init__(self, config: CBeTConfig):
        super().__init__()
        self.ln_1 = nn.LayerNorm(config.n_embd)
        self.attn = CausalSelfAttention(config)
        self.ln_2 = nn.LayerNorm(config.n_embd)
        self.mlp = nn.Sequential(
            nn.Linear(config.n_embd, 4 * config.n_embd),
            nn.GELU(),
            nn.Linear(4 * config.n_embd, config.n_embd),
            Dropout(config.dropout),
        )

    def forward(self, x: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        x = (x[:, -1:] if last_only else x) + self.attn(self.ln_1(x), last_only)
        return x + self.mlp(self.ln_2(x))


class CBeT(nn.Module):
    """GPT trunk + BeT head. Inputs are already normalised and masked."""

    def __init__(self, config: CBeTConfig):
        super().__init__()
        self.config = config
        seq_len = config.goal_tokens + config.window
        self.embed = nn.Linear(config.input_dim, config.n_embd)
        self.pos = nn.Parameter(torch.zeros(1, seq_len, config.n_embd))
        self.drop = Dropout(config.dropout)
        self.blocks = nn.ModuleList(Block(config) for _ in range(config.n_layer))
        self.ln_f = nn.LayerNorm(config.n_embd)
        head_dim = (
            config.n_bins * (1 + config.action_dim) if config.action_head == "bins" else config.action_dim
        )
        self.head = nn.Linear(config.n_embd, head_dim)
        self.apply(self._init_weights)
        for name, p in self.named_parameters():  # GPT-2 scaled init of residual projections
            if name.endswith("proj.weight") or name.endswith("mlp.2.weight"):
                nn.init.normal_(p, 0.0, 0.02 / math.sqrt(2 * config.n_layer))
        nn.init.normal_(self.pos, 0.0, 0.02)
        self.register_buffer(
            "obs_keep", torch.as_tensor(keep_mask(config.obs_dim, config.obs_keep)), persistent=False
        )
        self.register_buffer(
            "goal_keep", torch.as_tensor(keep_mask(config.obs_dim, config.goal_keep)), persistent=False
        )
        earlier = None if config.latest_only is None else 1.0 - keep_mask(config.obs_dim, config.latest_only)
        self.register_buffer(
            "earlier_keep", None if earlier is None else torch.as_tensor(earlier), persistent=False
        )

    def _noisy(self, x: torch.Tensor, keep: torch.Tensor) -> torch.Tensor:
        if not self.training or self.config.input_noise == 0.0:
            return x
        return x + torch.randn_like(x) * (self.config.input_noise * keep)

    @staticmethod
    def _init_weights(module: nn.Module) -> None:
        if isinstance(module, nn.Linear):
            nn.init.normal_(module.weight, 0.0, 0.02)
            if module.bias is not None:
                nn.init.zeros_(module.bias)
        elif isinstance(module, nn.LayerNorm):
            nn.init.ones_(module.weight)
            nn.init.zeros_(module.bias)

    def forward(
        self,
        obs: torch.Tensor,
        goal: torch.Tensor | None = None,
        label: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        """obs [B, T, D], goal [B, G, D], label [B, L] -> bin logits [B, T, K], offsets [B, T, K, A]
        (a continuous head: None, actions [B, T, A]).

        Without a goal (a "goal removed" run of a goal-conditioned model) the observation
        tokens keep the positions they have when a goal is present.
        """
        B, T, _ = obs.shape
        x = self._tokens(obs, goal, label)
        for block in self.blocks:
            x = block(x)
        return self._head(x[:, -T:])  # the goal positions' outputs are dropped

    def _tokens(
        self, obs: torch.Tensor, goal: torch.Tensor | None, label: torch.Tensor | None
    ) -> torch.Tensor:
        """The trunk's input: [goal tokens | observation tokens] embedded, positions added."""
        c = self.config
        B, T, _ = obs.shape
        obs = self._noisy(obs, self.obs_keep)
        if self.earlier_keep is not None and T > 1:
            obs = torch.cat([obs[:, :-1] * self.earlier_keep, obs[:, -1:]], dim=1)
        if c.conditioning == "label":
            if label is None:
                raise ValueError("this model is label-conditioned: pass `label`")
            obs = torch.cat([obs, label[:, None, :].expand(B, T, label.shape[-1])], dim=-1)
        tokens = self.embed(obs)
        pos = self.pos[:, c.goal_tokens : c.goal_tokens + T]
        if c.conditioning == "goal" and goal is not None:
            tokens = torch.cat([self.embed(self._noisy(goal, self.goal_keep)), tokens], dim=1)
            pos = self.pos[:, : goal.shape[1] + T]
        return self.drop(tokens + pos)

    def _head(self, x: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor]:
        """Trunk outputs [B, T, C] -> (logits [B, T, K], offsets [B, T, K, A]) or (None, actions [B, T, A])."""
        c = self.config
        out = self.head(self.ln_f(x))
        if c.action_head == "continuous":
            return None, out
        B, T, _ = out.shape
        return out[..., : c.n_bins], out[..., c.n_bins :].reshape(B, T, c.n_bins, c.action_dim)

    def forward_last(
        self, obs: torch.Tensor, goal: torch.Tensor | None = None, label: torch.Tensor | None = None
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        """`forward` for the last observation token only (what acting reads): the last block
        and the head run on one position instead of T, the same outputs to rounding."""
        x = self._tokens(obs, goal, label)
        for block in self.blocks[:-1]:
            x = block(x)
        logits, out = self._head(self.blocks[-1](x, last_only=True))
        return (None if logits is None else logits[:, -1]), out[:, -1]

    def losses(self, batch, bin_centers: torch.Tensor) -> dict[str, torch.Tensor]:
        """The training objective on a `Batch`, conditioned the way the model was configured."""
        c = self.config
        goal = batch.goal if c.conditioning == "goal" else None
        if goal is not None and self.training and c.goal_dropout > 0 and torch.rand(()) < c.goal_dropout:
            goal = None  # this batch trains the goal-removed policy
        logits, out = self(batch.obs, goal, batch.labels)
        if c.action_head == "continuous":
            action_loss = F.mse_loss(out, batch.actions)
            losses = {"loss": c.offset_loss_scale * action_loss, "action_loss": action_loss}
        else:
            losses = bet_loss(logits, out, batch.actions, bin_centers, batch.action_bins, c.focal_gamma,
                              c.offset_loss_scale)  # fmt: skip
        losses["action_error"] = action_error(logits, out, batch.actions, bin_centers)
        return losses

    @torch.no_grad()
    def act(
        self,
        obs: torch.Tensor,
        goal: torch.Tensor | None,
        label: torch.Tensor | None,
        bin_centers: torch.Tensor,
        temperature: float = 1.0,
        generator: torch.Generator | None = None,
    ) -> torch.Tensor:
        """The action for the last token of each window: sampled from the bins, or the
        continuous head's output (deterministic)."""
        logits, out = self.forward_last(obs, goal, label)
        if logits is None:
            return out
        return sample_actions(logits, out, bin_centers, temperature, generator)


# ---------------------------------------------------------------------------- loss


def focal_loss(logits: torch.Tensor, target: torch.Tensor, gamma: float = 2.0) -> torch.Tensor:
    """Mean of -(1 - p_t)^gamma log p_t over all positions (Lin et al. 2017)."""
    logp = F.log_softmax(logits.reshape(-1, logits.shape[-1]), dim=-1)
    logp_t = logp.gather(1, target.reshape(-1, 1)).squeeze(1)
    return (-((1 - logp_t.exp()) ** gamma) * logp_t).mean()


def bet_loss(
    logits: torch.Tensor,
    offsets: torch.Tensor,
    actions: torch.Tensor,
    bin_centers: torch.Tensor,
    action_bins: torch.Tensor | None = None,
    gamma: float = 2.0,
    offset_loss_scale: float = 1.0,
) -> dict[str, torch.Tensor]:
    """BeT objective: focal loss on the true action's bin + scale * MSE of that bin's offset.

    logits [B, T, K], offsets [B, T, K, A], actions [B, T, A], bin_centers [K, A];
    action_bins [B, T] (nearest centre of each action) is computed when not given.
    """
    if action_bins is None:
        action_bins = nearest_bin(actions, bin_centers)
    class_loss = focal_loss(logits, action_bins, gamma)
    idx = action_bins[..., None, None].expand(*action_bins.shape, 1, offsets.shape[-1])
    predicted = offsets.gather(-2, idx).squeeze(-2)  # [B, T, A]
    true_offset = actions - bin_centers[action_bins]
    offset_loss = F.mse_loss(predicted, true_offset)
    return {
        "loss": class_loss + offset_loss_scale * offset_loss,
        "class_loss": class_loss,
        "offset_loss": offset_loss,
    }


@torch.no_grad()
def action_error(
    logits: torch.Tensor | None, out: torch.Tensor, actions: torch.Tensor, bin_centers: torch.Tensor
) -> torch.Tensor:
    """Mean distance from the recorded action to the most likely one (the likeliest bin's centre
    plus its offset; the continuous head's output): an offline score in action units that
    reads the same for every head and every dataset. Not part of the objective."""
    if logits is None:
        predicted = out
    else:
        best = logits.argmax(dim=-1)  # [B, T]
        idx = best[..., None, None].expand(*best.shape, 1, out.shape[-1])
        predicted = bin_centers[best] + out.gather(-2, idx).squeeze(-2)
    return (predicted - actions).norm(dim=-1).mean()


def sample_actions(
    logits: torch.Tensor,
    offsets: torch.Tensor,
    bin_centers: torch.Tensor,
    temperature: float = 1.0,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """Sample a bin from logits [N, K] at `temperature`, then add its offset [N, K, A]."""
    if temperature <= 0:
        bins = logits.argmax(dim=-1)
    else:
        probs = F.softmax(logits / temperature, dim=-1)
        bins = torch.multinomial(probs, 1, generator=generator).squeeze(-1)
    chosen = offsets[torch.arange(len(bins)), bins]
    return bin_centers[bins] + chosen
