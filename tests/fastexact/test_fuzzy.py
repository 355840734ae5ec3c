"""Property test: FastExact counts fuzzy evidence exactly under pracmln's FuzzyLogic.

Random MLNs under ``FuzzyLogic``: a fuzzy predicate ``f(d)`` whose every atom
the evidence gives a degree of truth (0, 1 or between), beside a plain
``p(d)`` and a functional ``q(d,e!)``; 1-4 soft formulas, each a conjunction
of 1-3 literals on them (negated or not, variables and constants mixed).
pracmln's conjunction is the minimum of its literals and a negation is one
minus it, so a ground conjunction is the least degree of its fuzzy literals
times whether its other literals hold: FastExact counts it as a term of that
weight (:mod:`pracmln_fastexact.worldspace`, ``degrees``).

Reference: :mod:`tests.helpers.oracle`, which evaluates every ground formula
with pracmln's own fuzzy truth functions in every world.
"""

from __future__ import annotations

import pracmln_fastexact  # noqa: F401  (compat layer before pracmln)

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers.fe_support import TOL, assert_same, make_db, make_mln, query
from tests.helpers.oracle import oracle

DECLARATIONS = "#fuzzy\nf(d)\np(d)\nq(d,e!)\n"
ARGUMENTS = {"f": ("d",), "p": ("d",), "q": ("d", "e")}


@st.composite
def fuzzy_cases(draw) -> tuple[str, str, str]:
    """(MLN text, database text, queries) of a random fuzzy MLN."""
    constants = {
        "d": [f'"d{i}"' for i in range(draw(st.integers(1, 3)))],
        "e": [f'"e{i}"' for i in range(draw(st.integers(1, 2)))],
    }
    variables = {"d": ["?x", "?y"], "e": ["?z"]}

    def literal() -> str:
        pred = draw(st.sampled_from(sorted(ARGUMENTS)))
        args = [draw(st.sampled_from(constants[dom] + variables[dom])) for dom in ARGUMENTS[pred]]
        return ("!" if draw(st.booleans()) else "") + f"{pred}({','.join(args)})"

    weight = st.one_of(st.floats(-5, 5, allow_nan=False).map(lambda w: round(w, 4)), st.floats(700, 800))
    formulas = [
        f"{draw(weight)} " + " ^ ".join(literal() for _ in range(draw(st.integers(1, 3))))
        for _ in range(draw(st.integers(1, 4)))
    ]
    degree = st.one_of(st.sampled_from([0.0, 1.0]), st.floats(0.01, 0.99).map(lambda v: round(v, 3)))
    lines = [f"d = {{{', '.join(constants['d'])}}}", f"e = {{{', '.join(constants['e'])}}}"]
    lines += [f"{draw(degree)} f({c})" for c in constants["d"]]
    for c in constants["d"]:
        if draw(st.booleans()):
            lines.append(("!" if draw(st.booleans()) else "") + f"p({c})")
    used = sorted({pred for pred in ("p", "q") for f in formulas if f"{pred}(" in f})
    if not used:  # pracmln answers queries only on predicates its formulas use
        formulas.append(f"{draw(weight)} p(?x)")
        used = ["p"]
    queries = ",".join(draw(st.lists(st.sampled_from(used), min_size=1, max_size=2, unique=True)))
    return DECLARATIONS + "\n".join(formulas) + "\n", "\n".join(lines) + "\n", queries


@pytest.mark.parametrize("route", ["auto", "combinations", "enumeration"])
@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(case=fuzzy_cases())
def test_fuzzy_evidence_is_counted_exactly(route, case):
    mln_text, db_text, queries = case
    mln = make_mln(mln_text, logic="FuzzyLogic")
    db = make_db(mln, db_text)
    ref = oracle(mln, db, queries)
    inf = query(mln, db, queries, route=route)  # no fallback: refused before fuzzy evidence was counted
    assert not inf.stats["fallback"]
    assert_same(inf.results, ref.probs, what=f"FastExact vs oracle\n{mln_text}\n{db_text}")
    lz = inf.stats["log_partition"]
    assert abs(lz - ref.log_partition) <= TOL * max(1.0, abs(ref.log_partition)), (lz, ref.log_partition)


def test_a_query_on_a_fuzzy_atom_is_left_to_the_fallback():
    mln = make_mln(DECLARATIONS + '1.5 f(?x) ^ p(?x)\n', logic="FuzzyLogic")
    db = make_db(mln, 'd = {"d0"}\ne = {"e0"}\n0.4 f("d0")\n')
    ref = oracle(mln, db, 'f("d0"),p')
    inf = query(mln, db, 'f("d0"),p', fallback=True)  # a query on a fuzzy atom: not countable
    assert inf.stats["fallback"]
    assert_same(inf.results, ref.probs)
    with pytest.raises(Exception, match="fallback=True"):
        query(mln, db, 'f("d0"),p')
