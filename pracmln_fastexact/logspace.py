"""``log_sum``: ln sum exp(values), the one log-space sum FastExact uses.

Two library implementations, each where it is fast: numpy's
``logaddexp.reduce`` (a ufunc reduction, about 2 microseconds on the short
arrays of combination tables and components) and scipy's ``logsumexp``
(max-shifted and vectorised, faster from a few thousand values on, as in
class enumeration over many worlds; about 50 microseconds on short arrays).
Both are exact to a few ulps; an empty or all ``-inf`` input gives ``-inf``.

    >>> round(log_sum([0.0, 0.0]), 12) == round(__import__('math').log(2), 12)
    True
    >>> log_sum([])
    -inf
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from scipy.special import logsumexp

VECTORISED_FROM = 4096  # values; below, numpy's reduction is faster


def log_sum(values: Iterable[float] | np.ndarray) -> float:
    """ln(sum(exp(v) for v in values)), without overflow (weights of 700+)."""
    array = np.asarray(values if isinstance(values, np.ndarray) else list(values), dtype=float)
    if array.size == 0:
        return -np.inf
    if array.size >= VECTORISED_FROM:
        return float(logsumexp(array))
    return float(np.logaddexp.reduce(array, axis=None))
