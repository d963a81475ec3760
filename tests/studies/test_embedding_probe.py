"""The embedding probe study's ridge regression."""

import numpy as np
import pytest

from studies.embedding_probe import ridge_probe

pytestmark = pytest.mark.slow  # the studies' own pieces (studies/), not the library's


def test_the_ridge_probe_recovers_a_linear_read_out_and_not_noise():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(600, 20))
    signal = x @ rng.normal(size=20)
    found = ridge_probe(x[:400], signal[:400], x[400:], signal[400:])
    assert found["r2"] > 0.99 and found["mae"] < 0.05 * found["mean_predictor_mae"]
    noise = rng.normal(size=600)  # nothing in x predicts it
    missed = ridge_probe(x[:400], noise[:400], x[400:], noise[400:])
    assert missed["r2"] < 0.1
