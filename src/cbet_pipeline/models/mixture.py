"""A diagonal Gaussian mixture head: what the hierarchical baselines (relay imitation's subgoals)
predict where play holds several answers to one input and a single Gaussian (an MSE) would
average them.

A head's raw output [..., K (1 + 2 D)] holds per component a logit, a mean and a pre-softplus std.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F


def mixture_outputs(components: int, dim: int) -> int:
    """The width of a head's raw output."""
    return components * (1 + 2 * dim)


def spread_components(
    head: nn.Linear, components: int, dim: int, generator: torch.Generator | None = None
) -> None:
    """Start the components apart: each mean's bias uniform in [-1, 1] (normalised units), the rest
    as initialised: from one shared start the components would follow the same gradients."""
    with torch.no_grad():
        means = head.bias[components : components + components * dim]
        means.copy_(torch.rand(components * dim, generator=generator) * 2 - 1)


def split(raw: torch.Tensor, components: int, dim: int, min_std: float):
    """raw [..., K (1 + 2 D)] -> log weights [..., K], means [..., K, D], stds [..., K, D]."""
    logits, means, stds = raw.split([components, components * dim, components * dim], dim=-1)
    shape = (*raw.shape[:-1], components, dim)
    return F.log_softmax(logits, dim=-1), means.reshape(shape), F.softplus(stds.reshape(shape)) + min_std


def mixture_nll(raw: torch.Tensor, target: torch.Tensor, components: int, min_std: float) -> torch.Tensor:
    """Mean negative log-likelihood of `target` [..., D] under the mixture, per dimension (nats)."""
    dim = target.shape[-1]
    log_w, means, stds = split(raw, components, dim, min_std)
    z = (target[..., None, :] - means) / stds
    log_normal = -0.5 * z.pow(2) - stds.log() - 0.5 * math.log(2 * math.pi)
    return -torch.logsumexp(log_w + log_normal.sum(-1), dim=-1).mean() / dim


def mixture_choice(
    raw: torch.Tensor, components: int, dim: int, min_std: float, generator: torch.Generator | None = None
) -> torch.Tensor:
    """A component's mean [..., D]: drawn by the weights with `generator`, the likeliest without one.
    The mean, not a sample around it: the choice of mode is the point, the spread is noise."""
    log_w, means, _ = split(raw, components, dim, min_std)
    if generator is None:
        pick = log_w.argmax(-1)
    else:
        flat = log_w.reshape(-1, components).exp()
        pick = torch.multinomial(flat, 1, generator=generator).reshape(log_w.shape[:-1])
    return torch.gather(means, -2, pick[..., None, None].expand(*pick.shape, 1, dim)).squeeze(-2)
