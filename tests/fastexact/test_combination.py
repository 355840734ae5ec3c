"""Thesis section 5.1 on its own example: listing 5.3 with the evidence of
listing 5.4 (tables 5.1, 5.3 and 5.4, equation 5.3)."""

from __future__ import annotations

import math

from pracmln_fastexact import combination
from pracmln_fastexact.inference import GroundProblem

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pracmln import MLN, MLNQuery
from pracmln.mln.database import parse_db


@pytest.fixture(scope="module")
def listing_5_3():
    mln = MLN(grammar="PRACGrammar")
    for line in [
        "foo(x)",
        "bar(y)",
        "baz(y,z)",
        "40.0 foo(?v) ^ bar(?w)",
        "40.0 !foo(?v)",
        "40.0 baz(?v, ?w) ^ bar(?v)",
    ]:
        mln << line
    db = parse_db(mln, "x = {a, b}\ny = {0}\nz = {alpha}\nfoo(a)\n")[0]
    return mln, db


def readable(problem, term) -> str:
    """A merged term as the conjunction of table 5.3, e.g. ``bar(0) ^ !foo(b)``."""
    mrf, space = problem.mrf, problem.space
    parts = []
    for atom in mrf.gndatoms:
        v = space.var_of_atom[atom.idx]
        if v in term:
            parts.append(("" if term[v][1] == 1 else "!") + str(atom))
    return " ^ ".join(sorted(parts, key=lambda s: s.lstrip("!")))


def test_table_5_4_world_counts(listing_5_3):
    mln, db = listing_5_3
    problem = GroundProblem(mln.materialize(db).ground(db), [])
    variables = sorted({v for _, t in problem.formulas for v in t})
    # section 5.1.1: four ground formulas survive the conjunction with foo(a)
    assert len(problem.formulas) == 4
    table = combination.consistent_combinations(problem.space, problem.formulas, variables)
    exact = combination.world_table(problem.space, problem.formulas, variables)
    maximum, generated = {}, {}
    for combo, (term, count) in table.items():
        if combo:
            name = readable(problem, term)
            maximum[name] = count
            generated[name] = generated.get(name, 0) + exact[combo]
    # table 5.3 ("maximum number of worlds") and table 5.4 ("generated worlds")
    assert maximum == {
        "!foo(b)": 4,
        "bar(0)": 4,
        "bar(0) ^ foo(b)": 2,
        "bar(0) ^ baz(0,alpha)": 2,
        "bar(0) ^ !foo(b)": 2,
        "bar(0) ^ baz(0,alpha) ^ foo(b)": 1,
        "bar(0) ^ baz(0,alpha) ^ !foo(b)": 1,
    }
    assert generated == {
        "!foo(b)": 2,
        "bar(0)": 0,
        "bar(0) ^ foo(b)": 1,
        "bar(0) ^ baz(0,alpha)": 0,
        "bar(0) ^ !foo(b)": 1,
        "bar(0) ^ baz(0,alpha) ^ foo(b)": 1,
        "bar(0) ^ baz(0,alpha) ^ !foo(b)": 1,
    }
    assert sum(generated.values()) == 6
    # |X_f| = 2^3 - 6 worlds satisfy no formula
    assert exact[()] == 2


def test_denominator_from_table_5_1(listing_5_3):
    """Equation 5.3 against table 5.1: the eight worlds with foo(a) true have
    (!foo, foo^bar, baz^bar) counts (1,0,0) x2, (1,1,0), (1,1,1), (0,0,0) x2,
    (0,2,0), (0,2,1), all weights 40."""
    mln, db = listing_5_3
    rows = [(1, 0, 0), (1, 0, 0), (1, 1, 0), (1, 1, 1), (0, 0, 0), (0, 0, 0), (0, 2, 0), (0, 2, 1)]
    expected = math.log(math.fsum(math.exp(40.0 * sum(r)) for r in rows))
    result = MLNQuery(mln=mln, db=db, method="FastExact", queries="foo", multicore=False, route="combinations").run()
    assert result.stats["log_partition"] == pytest.approx(expected, abs=1e-9)
    # P(foo(b)) from table 5.1: worlds 5-8 against all eight
    num = math.fsum(math.exp(40.0 * sum(r)) for r in rows[4:])
    assert result.results["foo(b)"] == pytest.approx(num / math.exp(expected), abs=1e-9)
    assert result.results["foo(a)"] == 1.0


def test_combinations_are_downward_closed_and_unique(listing_5_3):
    mln, db = listing_5_3
    problem = GroundProblem(mln.materialize(db).ground(db), [])
    variables = sorted({v for _, t in problem.formulas for v in t})
    table = combination.consistent_combinations(problem.space, problem.formulas, variables)
    for combo in table:
        assert list(combo) == sorted(set(combo))
        for e in combo:
            assert tuple(x for x in combo if x != e) in table


def test_pairwise_compatible_but_jointly_inconsistent():
    """Three negated atoms of a functional block of three: every pair leaves a
    value, all three leave none, so the triple is no combination."""
    from pracmln_fastexact.worldspace import WorldSpace

    space = WorldSpace.from_blocks([("mutex", 3)], [None] * 3)
    formulas = [(1.0, space.term([(i, False)])) for i in range(3)]
    table = combination.consistent_combinations(space, formulas, [0])
    assert (0, 1, 2) not in table and (0, 1) in table
    exact = combination.world_table(space, formulas, [0])
    # each world (value) makes exactly two of the three formulas true
    assert exact == {(): 0, (0,): 0, (1,): 0, (2,): 0, (0, 1): 1, (0, 2): 1, (1, 2): 1}


def _space_and_terms(data, max_variables: int, empty_sets: bool):
    """A world space of binary and four-valued functional variables with drawn
    allowed values, and a function drawing terms over it (empty terms and
    empty negative constraints only if ``empty_sets``)."""
    from pracmln_fastexact.worldspace import BINARY, MUTEX, WorldSpace

    kinds = data.draw(st.lists(st.sampled_from([BINARY, MUTEX]), min_size=1, max_size=max_variables))
    allowed = [frozenset(data.draw(st.sets(st.integers(0, 1 if k == BINARY else 3), min_size=1))) for k in kinds]
    space = WorldSpace(kinds, [2 if k == BINARY else 4 for k in kinds], allowed, [], [])
    least = 0 if empty_sets else 1

    def constraint(v):
        if kinds[v] == BINARY or data.draw(st.booleans()):
            return (True, data.draw(st.integers(0, 1 if kinds[v] == BINARY else 3)))
        return (False, frozenset(data.draw(st.sets(st.integers(0, 3), min_size=least, max_size=3))))

    def term():
        return {v: constraint(v) for v in data.draw(st.sets(st.integers(0, len(kinds) - 1), min_size=least))}

    return space, term


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(st.data())
def test_compatible_is_conjoin_not_none(data):
    """WorldSpace.compatible (the compatibility graph's test) agrees with conjoin."""
    space, term = _space_and_terms(data, max_variables=4, empty_sets=True)
    a, b = term(), term()
    assert space.compatible(a, b) == (space.conjoin(a, b) is not None)


@settings(max_examples=300, deadline=None, derandomize=True, database=None)
@given(st.data())
def test_compatibility_graph_joins_exactly_the_pairs_that_conjoin(data):
    """The graph's conflicts, counted per variable with sparse products and
    pairwise merges, are exactly the pairs WorldSpace.conjoin refuses."""
    from itertools import combinations

    space, term = _space_and_terms(data, max_variables=5, empty_sets=False)
    drawn = [term() for _ in range(data.draw(st.integers(0, 12)))]
    # the grounder's terms each admit worlds (WorldSpace.term); one that admits none joins nothing
    terms = [t for t in drawn if all(space.count(v, c) > 0 for v, c in t.items())]
    dead = [t for t in drawn if t not in terms]
    graph = combination.compatibility_graph(space, [(1.0, t) for t in terms + dead])
    assert set(graph.nodes) == set(range(len(terms) + len(dead)))
    expected = {(i, j) for i, j in combinations(range(len(terms)), 2) if space.conjoin(terms[i], terms[j]) is not None}
    assert {tuple(sorted(edge)) for edge in graph.edges} == expected
