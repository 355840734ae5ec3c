"""pracmln_fastexact.logspace: the log-space sum, both implementations."""

from __future__ import annotations

import math

from pracmln_fastexact import logspace

import numpy as np
import pytest


@pytest.mark.parametrize('size', [0, 1, 3, logspace.VECTORISED_FROM - 1, logspace.VECTORISED_FROM, 10_000])
def test_log_sum_both_implementations(size):
    """log_sum == ln sum exp, in either implementation, at weights of 700+."""
    rng = np.random.default_rng(size)
    values = rng.uniform(690, 810, size)
    if size > 2:
        values[1] = -np.inf
    expected = math.log(math.fsum(math.exp(v - 800) for v in values if v > -np.inf)) + 800 if size else -math.inf
    got = logspace.log_sum(values)
    assert got == expected or abs(got - expected) <= 1e-12 * abs(expected)
    assert logspace.log_sum([-np.inf] * size) == -math.inf
