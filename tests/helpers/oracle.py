"""Exact reference inference for the FastExact tests, independent of FastExact.

It evaluates equation 2.5 of the thesis (section 2.4.4) literally,

    P(Q | E) = sum_{x |= Q, E} exp(sum_i w_i n_i(x)) / sum_{x |= E} exp(sum_i w_i n_i(x)),

over pracmln's own world space: ``mrf.worlds()`` (the same iterator as
pracmln's ``EnumerationAsk``, ``pracmln/mln/inference/exact.py``), which
yields one world per combination of values of the MRF variables, so the
mutex blocks of functional (``!``) and soft-functional (``?``) predicates
(thesis section 2.4.7) and the evidence are respected.  Unlike
EnumerationAsk it

* grounds every formula completely (``formula.itergroundings(mrf,
  simplify=False)``), so ground formulas decided by the evidence contribute
  their constant factor and ``log_partition`` is ln Z given the evidence;
* sums in log space (log-sum-exp), so weights of 700-800 -- the final design's
  ``c + ln(count)`` weights with a large ``c`` -- do not overflow
  (EnumerationAsk multiplies ``numpy.exp`` values and returns NaN once a
  world's weight sum passes ~709.78 = ln(max float)).

Each ground formula is evaluated by pracmln's own truth function (``gf(world)``),
once per distinct assignment of its ground atoms; the result is spread over the
worlds with numpy.  Only for small MRFs (a few hundred thousand worlds at most).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import islice

import pracmln_fastexact  # noqa: F401  (compat layer first)

import numpy as np
from pracmln.mln.constants import HARD
from pracmln.mln.inference.infer import Inference
from pracmln.mln.util import parse_queries

CHUNK = 1 << 15
MAX_WORLDS = 1 << 22


class OracleUnsatisfiable(Exception):
    """No world is compatible with the evidence and the hard formulas."""


@dataclass
class OracleResult:
    probs: dict  # str(ground query) -> probability
    logprobs: dict  # str(ground query) -> ln probability (-inf if 0)
    log_partition: float  # ln Z given the evidence (all groundings)
    worlds: int  # worlds enumerated (before hard formulas)
    ground_formulas: int = 0
    queries: list = field(default_factory=list)
    # ln(worlds) + the sum of all positive soft ground-formula weights: an upper
    # bound on ln of any partial sum EnumerationAsk forms in linear space
    log_weight_bound: float = 0.0


def _logaddexp_reduce(values: np.ndarray) -> float:
    if values.size == 0:
        return -math.inf
    m = float(np.max(values))
    if m == -math.inf:
        return -math.inf
    return m + math.log(float(np.sum(np.exp(values - m))))


def _truth_vector(formula, block: np.ndarray, template: list) -> np.ndarray:
    """Truth value of a ground formula in every world (row) of ``block``."""
    idx = sorted({a.idx for a in formula.gndatoms()})
    if not idx:
        t = formula.truth(template) if hasattr(formula, 'truth') else formula(template)
        return np.full(block.shape[0], float(t))
    sub = block[:, idx]
    patterns, inverse = np.unique(sub, axis=0, return_inverse=True)
    values = np.empty(len(patterns))
    world = list(template)
    for k, pattern in enumerate(patterns):
        for i, v in zip(idx, pattern):
            world[i] = float(v)
        t = formula(world)
        if t is None:
            raise AssertionError('ground formula %s undefined in a complete world' % formula)
        values[k] = float(t)
    return values[np.asarray(inverse).reshape(-1)]


def oracle_mrf(mrf, queries, **params) -> OracleResult:
    """Exact marginals of ``queries`` on a grounded MRF (``mln.materialize(db).ground(db)``).

    ``queries`` is what ``MLNQuery`` accepts: a comma-separated string of
    predicate names / formulas, or a list of them.  ``params`` may hold
    pracmln's ``cw``/``cw_preds``.  The MRF's evidence is completed exactly as
    every pracmln Inference does (``Inference.__init__``), which is also where
    the queries are expanded, so the result keys are EnumerationAsk's.
    """
    if isinstance(queries, str):
        queries = parse_queries(mrf.mln, queries)
    base = Inference(mrf, queries, **params)  # query expansion + evidence completion only
    for variable in mrf.variables:
        variable.consistent(mrf.evidence, strict=False)
    groundings = []
    for f in mrf.formulas:
        for gf in f.itergroundings(mrf, simplify=False):
            groundings.append((gf, f.weight))
    nworlds = 1
    for v in mrf.variables:
        nworlds *= v.valuecount(mrf.evidence)
    if nworlds > MAX_WORLDS:
        raise ValueError('oracle: %d worlds is too many to enumerate' % nworlds)
    qs = base.queries
    logz_parts = []
    lognum_parts = [[] for _ in qs]
    seen = 0
    it = mrf.worlds()
    while True:
        rows = list(islice(it, CHUNK))
        if not rows:
            break
        seen += len(rows)
        if any(v is None for v in rows[0]):
            raise AssertionError('oracle: world with unassigned atoms')
        block = np.array(rows, dtype=float)
        template = [float(v) for v in rows[0]]
        logw = np.zeros(block.shape[0])
        allowed = np.ones(block.shape[0], dtype=bool)
        for gf, w in groundings:
            t = _truth_vector(gf, block, template)
            if w == HARD:
                allowed &= t == 1.0
            else:
                logw += float(w) * t
        logw = np.where(allowed, logw, -math.inf)
        logz_parts.append(_logaddexp_reduce(logw))
        for i, q in enumerate(qs):
            t = _truth_vector(q, block, template)
            lognum_parts[i].append(_logaddexp_reduce(np.where(t > 0, logw, -math.inf)))
    logz = _logaddexp_reduce(np.array(logz_parts))
    if logz == -math.inf:
        raise OracleUnsatisfiable('no world satisfies the evidence and the hard formulas')
    probs, logprobs = {}, {}
    for q, parts in zip(qs, lognum_parts):
        ln = _logaddexp_reduce(np.array(parts)) - logz
        logprobs[str(q)] = ln
        probs[str(q)] = math.exp(ln) if ln > -math.inf else 0.0
    bound = math.log(max(seen, 1)) + sum(max(float(w), 0.0) for _, w in groundings if w != HARD)
    return OracleResult(probs, logprobs, logz, seen, len(groundings), [str(q) for q in qs], bound)


def oracle(mln, db, queries, **params) -> OracleResult:
    """Like :func:`oracle_mrf`, grounding ``mln`` with ``db`` first (fresh MRF)."""
    mrf = mln.materialize(db).ground(db)
    return oracle_mrf(mrf, queries, **params)
