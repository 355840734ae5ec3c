"""The paired bootstrap's replicates are the scores of resampled objects (sim_eval.statistics)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_eval import baselines, statistics

objects = st.lists(st.tuples(st.floats(0.0, 1.0), st.booleans(), st.integers(0, 2)), min_size=1, max_size=40).filter(
    lambda rows: len({s for *_, s in rows}) == len(set(range(max(s for *_, s in rows) + 1)))
)


@settings(max_examples=60, deadline=None)
@given(objects, st.integers(0, 2**32 - 1))
def test_every_replicate_scores_the_objects_it_drew(rows, seed):
    p = np.array([r[0] for r in rows])
    y = np.array([float(r[1]) for r in rows])
    strata = np.array([r[2] for r in rows])
    groups = [np.flatnonzero(strata == s) for s in sorted(set(strata))]
    counts = statistics._resampled(groups, len(rows), np.random.default_rng(seed))
    assert counts.shape == (statistics.BOOTSTRAP_REPLICATES, len(rows))
    for g in groups:  # every replicate draws as many objects from a stratum as it has, and only from it
        assert np.all(counts[:, g].sum(axis=1) == len(g))
    # calibration_error rounds each bin's means to 6 decimals (its reliability table), the replicates do not
    for score, tolerance in (
        (baselines.brier, 1e-12),
        (baselines.accuracy, 1e-12),
        (baselines.calibration_error, 2e-6),
    ):
        replicated = statistics._replicates(score, p, y, counts)
        for r in range(0, statistics.BOOTSTRAP_REPLICATES, 397):  # a few replicates, scored the plain way
            drawn = np.repeat(np.arange(len(rows)), counts[r].astype(int))
            expected = score(p[drawn].tolist(), (y[drawn] > 0.5).tolist())
            assert replicated[r] == pytest.approx(expected, abs=tolerance)
