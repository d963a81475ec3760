"""Studies: each answers one question with trained policies and rollouts, and backs a figure in
docs/ (`python -m studies.<name> --help`, from the project's root). Outside the package: they
use the library, they are not part of it."""

import cbet_pipeline  # noqa: F401  (before any torch import below: it sets GOMP_SPINCOUNT before torch loads OpenMP)
