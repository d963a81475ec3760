"""One call that fixes every source of run-to-run variation we control.

A given configuration on a given machine must give the same bits: the seed is set before
anything random is created (the model's initial weights included), and the thread count
comes from the configuration, since a reduction split over two threads rounds differently
from one over one thread.
"""

from __future__ import annotations

import random

import numpy as np
import torch


def seed_everything(seed: int, num_threads: int | None = None) -> torch.Generator:
    """Seed Python, NumPy's global state and torch; fix torch's thread count. Returns a
    torch generator seeded with `seed` for code that draws from its own stream."""
    if num_threads is not None:
        torch.set_num_threads(int(num_threads))
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    return torch.Generator().manual_seed(seed)


def derived_seed(*entropy: int, bits: int = 32) -> int:
    """A well-mixed `bits`-bit seed from integers (a base seed and indices): a stream of its own
    for each episode, rollout or epoch, stable when the number of them changes."""
    word = int(np.random.SeedSequence([int(e) for e in entropy]).generate_state(1)[0])
    return word & ((1 << bits) - 1)
