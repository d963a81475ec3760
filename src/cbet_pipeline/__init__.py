"""cbet-pipeline: Conditional Behavior Transformers from uncurated play data."""

import os
import sys
import warnings

# torch's OpenMP threads spin only briefly (300 iterations, microseconds) before they sleep at
# the end of a parallel region, not libgomp's default 300,000 (milliseconds). On a shared
# 2-core machine a long-spinning thread holds its core while its partner waits for the core
# the competing process holds, and every one of a training step's hundreds of small parallel
# regions pays for it: 3.6x slower beside one busy process with the default, about 1.8x with
# this, as fast alone, the same bits (docs/scaling.md). libgomp reads it once, when torch
# loads it, so it is set before anything imports torch; a GOMP_SPINCOUNT or OMP_WAIT_POLICY
# the user set wins.
SPIN_COUNT = "300"
if "GOMP_SPINCOUNT" not in os.environ and "OMP_WAIT_POLICY" not in os.environ:
    if "torch" in sys.modules:
        warnings.warn("torch was imported before cbet_pipeline, so its OpenMP threads spin for milliseconds "
                      f"while they wait; import cbet_pipeline first or set GOMP_SPINCOUNT={SPIN_COUNT}",
                      stacklevel=2)  # fmt: skip
    os.environ["GOMP_SPINCOUNT"] = SPIN_COUNT

__version__ = "0.1.0"
