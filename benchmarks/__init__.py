"""Speed benchmarks: `python -m benchmarks.bench <benchmark>` (the pipeline's hot paths) and
`python -m benchmarks.authors_cbet` (the authors' C-BeT model timed beside ours). Outside the
package: they measure the library, they are not part of it."""

import cbet_pipeline  # noqa: F401  (before any torch import below: it sets GOMP_SPINCOUNT before torch loads OpenMP)
