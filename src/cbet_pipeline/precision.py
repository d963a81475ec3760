"""Which float precision a CPU computes fast: bfloat16 only where it is native.

On CPUs with AVX-512 BF16 or AMX, bf16 autocast makes a ResNet-18 step 3-4x faster; on the
others PyTorch emulates it, and the same forward pass is about 30x slower than float32
(4 vs 133 images/s at 96 px on a 2-core AVX2 EPYC). `auto` picks for the machine at hand;
configs save the precision they resolved to, so an encoder embeds as it was trained."""

from __future__ import annotations

from functools import cache
from pathlib import Path

PRECISIONS = ("auto", "bfloat16", "float32")
NATIVE_BF16_FLAGS = ("avx512_bf16", "amx_bf16")


@cache
def native_bf16() -> bool:
    """Whether this CPU has bf16 arithmetic (Linux /proc/cpuinfo flags; False elsewhere)."""
    try:
        flags = Path("/proc/cpuinfo").read_text().split()
    except OSError:
        return False
    return any(flag in flags for flag in NATIVE_BF16_FLAGS)


def resolve_precision(precision: str, what: str = "precision") -> str:
    """'bfloat16' or 'float32': `auto` becomes bfloat16 only on a CPU with native bf16."""
    if precision not in PRECISIONS:
        raise ValueError(f"{what} must be one of {PRECISIONS}, got {precision!r}")
    if precision == "auto":
        return "bfloat16" if native_bf16() else "float32"
    return precision
