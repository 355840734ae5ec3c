"""Hard definitions ``a <=> phi`` are eliminated before counting (definitions.py)."""

from __future__ import annotations

import pracmln_fastexact  # noqa: F401  (compat layer before pracmln)
from pracmln_fastexact import definitions

import pytest
from pracmln.logic.common import Logic

from tests.helpers.fe_support import TOL, assert_same, make_db, make_mln, query
from tests.helpers.oracle import oracle

# meals in small: usesAny(p,u) aggregates usesFor(p,u,g) over the foods g
MEALS = """
consumes(person, food)
usesFor(person, utensil, food)
usesAny(person, utensil)
usesAny(?p, ?u) <=> EXIST ?g (usesFor(?p, ?u, ?g)).
1.2 consumes(?p, ?g)
0.7 usesFor(?p, "Plate", ?g) ^ consumes(?p, ?g)
-1.5 usesFor(?p, "Cup", ?g) ^ consumes(?p, ?g)
-3.0 usesFor(?p, ?u, ?g) ^ !consumes(?p, ?g)
"""
DOMAINS = """
person = {"Anna", "Bert"}
utensil = {"Plate", "Cup"}
food = {"Bread", "Tea"}
"""


def _run(mln_text, db_text, queries, **params):
    mln = make_mln(mln_text)
    db = make_db(mln, db_text)
    ref = oracle(mln, db, queries)
    inf = query(mln, db, queries, **params)
    assert_same(inf.results, ref.probs, what='FastExact vs oracle')
    assert abs(inf.stats['log_partition'] - ref.log_partition) <= TOL * max(1.0, abs(ref.log_partition))
    return inf


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
def test_aggregate_definitions_are_eliminated(route):
    """Every usesAny atom is eliminated; without the definitions' coupling the
    problem falls apart into one component per person and food (and Anna's
    Tea, consumed by evidence, into one per utensil)."""
    inf = _run(MEALS, DOMAINS + 'consumes("Anna", "Tea")\n', 'usesAny,consumes', route=route)
    assert inf.stats['definitions'] == 4, inf.stats
    assert inf.stats['components'] == 5, inf.stats
    assert inf.stats['conditioned'] == 0, inf.stats


def test_evidence_on_the_defined_atom_keeps_the_definition():
    inf = _run(MEALS, DOMAINS + 'usesAny("Anna", "Cup")\n!usesAny("Bert", "Plate")\n', 'usesAny,usesFor,consumes')
    assert inf.stats['definitions'] == 2, inf.stats  # the two atoms without evidence


def test_defined_atom_in_a_soft_formula_is_not_eliminated():
    inf = _run(MEALS + '0.4 usesAny(?p, "Cup")\n', DOMAINS, 'usesAny,consumes')
    assert inf.stats['definitions'] == 2, inf.stats  # only the Plate atoms


def test_defined_atom_in_two_hard_formulas_is_not_eliminated():
    text = MEALS + 'usesAny(?p, "Plate") => consumes(?p, "Bread").\n'
    inf = _run(text, DOMAINS, 'usesAny,consumes')
    assert inf.stats['definitions'] == 2, inf.stats  # only the Cup atoms


@pytest.mark.parametrize(
    'formula, defined',
    [
        ('a(?x) <=> (b(?x) v c(?x)).', 2),
        ('(b(?x) ^ !c(?x)) <=> a(?x).', 2),
        ('!a(?x) <=> (b(?x) v c(?x)).', 2),
        ('a(?x) <=> (a(?x) v b(?x)).', 0),  # a is in its own definition: not one
        ('a(?x) <=> b(?x).', 2),  # both sides are atoms: one of them goes
        ('a(?x) <=> b(?y).', 0),  # each a(x) defined twice (y has two values)
    ],
)
def test_shapes_of_definitions(formula, defined):
    text = 'a(d)\nb(d)\nc(d)\n0.8 b(?x) ^ c(?x)\n-0.3 c(?x)\n' + formula + '\n'
    inf = _run(text, 'd = {"k", "l"}\n', 'a,b,c')
    assert inf.stats['definitions'] == defined, inf.stats


def test_split_definition_negates_phi_for_a_negated_atom():
    mln = make_mln('a(d)\nb(d)\nc(d)\n!a(?x) <=> (b(?x) v c(?x)).\n')
    db = make_db(mln, 'd = {"k"}\n')
    mrf = mln.materialize(db).ground(db)
    (gf,) = mrf.mln.formulas[0].itergroundings(mrf, simplify=False)
    atom, phi = definitions.split_definition(gf, mrf.evidence)
    assert atom == mrf.gndatom('a("k")').idx
    assert isinstance(phi, Logic.Negation) and str(phi.children[0]) == 'b("k") v c("k")'
    assert definitions.split_definition(gf.children[1], mrf.evidence) is None
