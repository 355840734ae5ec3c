"""Small helpers shared by the FastExact tests: build MLNs/DBs from text, run
the methods, compare results."""

from __future__ import annotations

import math
import warnings

import pracmln_fastexact  # noqa: F401  (compat layer first)

import numpy as np
from pracmln import MLN, MLNQuery
from pracmln.mln.database import parse_db

TOL = 1e-9


def make_mln(text: str, grammar: str = 'PRACGrammar', logic: str = 'FirstOrderLogic') -> MLN:
    mln = MLN(grammar=grammar, logic=logic)
    mln << text
    return mln


def make_db(mln: MLN, text: str):
    """One database from .db text (domains as ``dom = {A, B}`` lines)."""
    dbs = parse_db(mln, text)
    assert len(dbs) == 1
    return dbs[0]


def query(mln, db, queries, method='FastExact', **params):
    """``MLNQuery(...).run()``, the inference object (``.results``, ``.stats``)."""
    with warnings.catch_warnings(), np.errstate(all='ignore'):
        warnings.simplefilter('ignore', RuntimeWarning)
        return MLNQuery(mln=mln, db=db, method=method, queries=queries, multicore=False, verbose=False, **params).run()


def enumeration_ask(mln, db, queries, **params) -> dict:
    return {k: float(v) for k, v in query(mln, db, queries, method='EnumerationAsk', **params).results.items()}


def close(p: float, q: float, tol: float = TOL) -> bool:
    """|p - q| <= tol, and for positive (possibly tiny) values also |ln p - ln q| <= tol."""
    if not (math.isfinite(p) and math.isfinite(q)):
        return False
    if abs(p - q) > tol:
        return False
    return not (p > 1e-300 and q > 1e-300 and abs(math.log(p) - math.log(q)) > tol)


def assert_same(got: dict, expected: dict, tol: float = TOL, what: str = '') -> None:
    """Same keys, every probability close (see :func:`close`)."""
    got = {k: float(v) for k, v in got.items()}
    expected = {k: float(v) for k, v in expected.items()}
    assert set(got) == set(expected), '%s keys differ: got %s, expected %s' % (what, sorted(got), sorted(expected))
    bad = {k: (got[k], expected[k]) for k in expected if not close(got[k], expected[k], tol)}
    assert not bad, '%s mismatches (got, expected): %r' % (what, bad)
