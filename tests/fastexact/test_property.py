"""Property test: FastExact equals exact enumeration on random conjunctive MLNs.

Random MLNs in PRACGrammar (thesis section 2.4.7): up to 4 predicates of arity
1-2 over 1-2 domains with 1-3 (quoted) constants each; each predicate plain,
functional (``!``) or soft functional (``?``) on one argument; 1-4 formulas,
each a conjunction of 1-3 literals (negated or not, variables and constants
mixed, variables shared), weight in [-5, 800] -- small and final-design-sized
(c + ln(count) with c >= 700) -- or hard (a trailing ``.``), a hard formula
sometimes a disjunction.  Random evidence that respects the (soft) functional
blocks, random queries (predicate names or ground atoms).

Reference: :mod:`tests.helpers.oracle` (equation 2.5 in log space over ``mrf.worlds()``),
and pracmln's EnumerationAsk where its linear-space sums cannot overflow.
Evidence that contradicts a hard formula must make every method raise.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import pracmln_fastexact  # noqa: F401  (compat layer before pracmln)

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pracmln.mln.errors import SatisfiabilityException

from tests.helpers.fe_support import TOL, assert_same, enumeration_ask, make_db, make_mln, query
from tests.helpers.oracle import OracleUnsatisfiable, oracle

pytestmark = pytest.mark.slow  # hundreds of generated MLNs per route

MAX_WORLDS = 1 << 13  # keeps the oracle and EnumerationAsk fast
MAX_ENUM_WORK = 150_000  # worlds x ground formulas for an EnumerationAsk run


@dataclass
class Case:
    mln_text: str
    db_text: str
    queries: str

    def __repr__(self):  # readable falsifying examples
        return 'Case(\nMLN:\n%s\nDB:\n%s\nQUERIES: %s\n)' % (self.mln_text, self.db_text, self.queries)


weights = st.one_of(
    st.floats(-5, 5, allow_nan=False).map(lambda w: round(w, 4)),
    st.floats(700, 800, allow_nan=False).map(lambda w: round(w, 4)),
    st.sampled_from([-5.0, 0.0, 1.0, 800.0]),
)


SOFT_CONNECTIVES = ('%s v %s', '%s => %s', '!(%s ^ %s)', '%s <=> %s')


@st.composite
def cases(draw, soft_connectives: bool = False, definition: bool = False) -> Case:
    """A random MLN, evidence and queries; with ``soft_connectives`` a soft
    formula of two literals is sometimes a disjunction, implication,
    negated conjunction or equivalence (FastExact's ``fallback=True``); with
    ``definition`` a new predicate ``dfn`` is defined by a hard
    biimplication (see :func:`definition_formula`) and always queried."""
    ndoms = draw(st.integers(1, 2))
    doms = {'d%d' % i: ['"c%d%d"' % (i, j) for j in range(draw(st.integers(1, 3)))] for i in range(ndoms)}
    preds = []  # (name, argdoms, kind, functional position)
    for i in range(draw(st.integers(1, 4))):
        argdoms = [draw(st.sampled_from(sorted(doms))) for _ in range(draw(st.integers(1, 2)))]
        kind = draw(st.sampled_from(['plain', 'functional', 'soft']))
        pos = draw(st.integers(0, len(argdoms) - 1)) if kind != 'plain' else None
        preds.append(('p%d' % i, argdoms, kind, pos))

    def literal(pool):
        name, argdoms, _, _ = draw(st.sampled_from(preds))
        args = []
        for d in argdoms:
            if draw(st.integers(0, 9)) < 7:
                args.append('?%sv%d' % (d, draw(st.integers(0, pool - 1))))
            else:
                args.append(draw(st.sampled_from(doms[d])))
        neg = '!' if draw(st.integers(0, 9)) < 3 else ''
        return name, '%s%s(%s)' % (neg, name, ','.join(args))

    formulas, used = [], set()
    for _ in range(draw(st.integers(1, 4))):
        pool = draw(st.integers(1, 2))  # variables per domain: 1 forces sharing
        lits = [literal(pool) for _ in range(draw(st.integers(1, 3)))]
        hard = draw(st.integers(0, 9)) == 0
        disjunction = hard and len(lits) > 1 and draw(st.booleans())
        connective = (
            soft_connectives
            and not hard
            and len(lits) > 1
            and draw(st.booleans())
            and draw(st.sampled_from(SOFT_CONNECTIVES))
        )
        if disjunction or connective:
            lits = lits[:2]
        used.update(n for n, _ in lits)
        body = [t for _, t in lits]
        if disjunction:
            formulas.append('%s.' % ' v '.join(body))
        elif connective:
            formulas.append('%s %s' % (repr(draw(weights)), connective % tuple(body)))
        elif hard:
            formulas.append('%s.' % ' ^ '.join(body))
        else:
            formulas.append('%s %s' % (repr(draw(weights)), ' ^ '.join(body)))

    if definition:
        dom, extra = draw(definition_formulas(doms, preds, literal))
        formulas.extend(extra)
        preds.append(('dfn', [dom], 'plain', None))
        used.update(re.findall(r'(\w+)\(', ' '.join(extra)))

    # evidence, block by block, consistent with the functional constraints
    evidence, blocks = [], []
    for name, argdoms, kind, pos in preds:
        if name not in used:
            continue
        others = [d for k, d in enumerate(argdoms) if k != pos]
        keys = [[]]
        for d in others:
            keys = [k + [c] for k in keys for c in doms[d]]
        for key in keys:
            if kind == 'plain':
                blocks.append((kind, None, name, key))
                continue
            atoms = []
            for c in doms[argdoms[pos]]:
                args = list(key)
                args.insert(pos, c)
                atoms.append('%s(%s)' % (name, ','.join(args)))
            blocks.append((kind, atoms, name, key))

    def plain_atom(name, key):
        return '%s(%s)' % (name, ','.join(key))

    remaining = []
    for kind, atoms, name, key in blocks:
        choice = draw(st.integers(0, 3))
        if name == 'dfn' and draw(st.integers(0, 3)):
            choice = 2  # mostly leave the defined atoms open
        if kind == 'plain':
            atom = plain_atom(name, key)
            if choice == 0:
                evidence.append(atom)
            elif choice == 1:
                evidence.append('!' + atom)
            remaining.append(1 if choice < 2 else 2)
            continue
        n = len(atoms)
        if choice == 0:  # one atom true
            evidence.append(draw(st.sampled_from(atoms)))
            remaining.append(1)
        elif choice == 1:  # some atoms false
            limit = n if kind == 'soft' else n - 1  # a functional block keeps one value
            false = draw(st.lists(st.sampled_from(atoms), unique=True, max_size=limit))
            evidence.extend('!' + a for a in false)
            remaining.append(n - len(false) + (1 if kind == 'soft' else 0))
        else:
            remaining.append(n + (1 if kind == 'soft' else 0))
    # too many worlds: fix further blocks completely
    total = math.prod(remaining)
    for i, (kind, atoms, name, key) in enumerate(blocks):
        if total <= MAX_WORLDS:
            break
        if remaining[i] > 1:
            if kind == 'plain':
                atom = plain_atom(name, key)
                evidence = [e for e in evidence if e.lstrip('!') != atom]
                evidence.append(draw(st.sampled_from([atom, '!' + atom])))
            else:
                evidence = [e for e in evidence if e.lstrip('!') not in atoms]
                evidence.append(draw(st.sampled_from(atoms)))
            total //= remaining[i]
            remaining[i] = 1

    qitems = []
    for _ in range(draw(st.integers(1, 3))):
        name, argdoms, _, _ = draw(st.sampled_from([p for p in preds if p[0] in used]))
        if draw(st.booleans()):
            qitems.append(name)
        else:
            qitems.append('%s(%s)' % (name, ','.join(draw(st.sampled_from(doms[d])) for d in argdoms)))
    if definition:
        qitems.append(draw(st.sampled_from(['dfn'] + ['dfn(%s)' % c for c in doms[preds[-1][1][0]]])))
    qitems = list(dict.fromkeys(qitems))

    decls = []
    for name, argdoms, kind, pos in preds:
        args = [
            d + ('!' if k == pos and kind == 'functional' else '?' if k == pos and kind == 'soft' else '')
            for k, d in enumerate(argdoms)
        ]
        decls.append('%s(%s)' % (name, ','.join(args)))
    mln_text = '\n'.join(decls + formulas) + '\n'
    db_text = '\n'.join(['%s = {%s}' % (d, ', '.join(cs)) for d, cs in doms.items()] + evidence) + '\n'
    return Case(mln_text, db_text, ','.join(qitems))


@st.composite
def definition_formulas(draw, doms, preds, literal) -> tuple[str, list[str]]:
    """``dfn``'s domain and a hard definition of ``dfn(?x)`` by a disjunction,
    conjunction or existential of random literals, in random orientation and
    sign; sometimes also a soft formula on ``dfn`` (which keeps FastExact from
    eliminating it unless the weight is 0 or the evidence decides it)."""
    dom = draw(st.sampled_from(sorted(doms)))
    var = '?%sv0' % dom
    parts = [literal(2)[1] for _ in range(draw(st.integers(1, 3)))]
    shape = draw(st.sampled_from(['or', 'and', 'exist']))
    binary = [(name, argdoms) for name, argdoms, *_ in preds if len(argdoms) == 2]
    if shape == 'exist' and binary:  # dfn(?x) <=> EXIST ?y (p(?x, ?y)), as in meals
        name, (first, second) = draw(st.sampled_from(binary))
        head_arg = var if first == dom else draw(st.sampled_from(doms[first]))
        body = 'EXIST ?%sv1 (%s(%s,?%sv1))' % (second, name, head_arg, second)
    else:
        body = (' ^ ' if shape == 'and' else ' v ').join(parts)
    head = draw(st.sampled_from(['', '!'])) + 'dfn(%s)' % var
    out = []
    if draw(st.integers(0, 3)) == 0:
        out.append('%s dfn(%s) ^ %s' % (repr(draw(weights)), var, literal(2)[1]))
    out.append(('%s <=> (%s).' % (head, body)) if draw(st.booleans()) else ('(%s) <=> %s.' % (body, head)))
    return dom, out


UNSAT = (OracleUnsatisfiable, SatisfiabilityException)
#: The same examples on every run, however slow or large they are.
REPRODUCIBLE = dict(
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
)


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
@settings(max_examples=150, **REPRODUCIBLE)
@given(case=cases())
def test_fastexact_equals_exact_enumeration(route, case):
    """FastExact == oracle (1e-9, logs for tiny values, ln Z too) == EnumerationAsk,
    on each route (thesis section 5.1's formula combinations, or FastExact's
    enumeration of value classes, or the automatic choice)."""
    mln = make_mln(case.mln_text)
    db = make_db(mln, case.db_text)
    try:
        ref = oracle(mln, db, case.queries)
    except UNSAT:
        ref = None
    if ref is None:
        # the evidence contradicts a hard formula: FastExact must refuse, with pracmln's
        # SatisfiabilityException as EnumerationAsk does when it notices.  (pracmln's
        # EnumerationAsk is not asked: it silently ignores some violated hard
        # formulas, see test_thesis_examples.test_hard_formula_violated_by_evidence.)
        try:
            inf = query(mln, db, case.queries, route=route)
        except SatisfiabilityException:
            return
        raise AssertionError('FastExact answered an unsatisfiable case: %r' % (inf.results,))
    inf = query(mln, db, case.queries, route=route)
    assert_same(inf.results, ref.probs, what='FastExact vs oracle')
    if route != 'auto':
        assert inf.stats['route'] == route, inf.stats
    lz = inf.stats['log_partition']
    assert abs(lz - ref.log_partition) <= TOL * max(1.0, abs(ref.log_partition)), (lz, ref.log_partition)
    if ref.log_weight_bound < 700 and ref.worlds * max(1, ref.ground_formulas) <= MAX_ENUM_WORK:
        enum = enumeration_ask(mln, db, case.queries)
        assert all(math.isfinite(p) for p in enum.values()), enum
        assert_same(inf.results, enum, what='FastExact vs EnumerationAsk')


def _equals_oracle(case: Case, what: str, **params):
    """FastExact (``params``) equals the oracle, ln Z included, and returns its
    inference; on an unsatisfiable case it must raise, and None is returned."""
    mln = make_mln(case.mln_text)
    db = make_db(mln, case.db_text)
    try:
        ref = oracle(mln, db, case.queries)
    except UNSAT:
        with pytest.raises(SatisfiabilityException):
            query(mln, db, case.queries, **params)
        return None
    inf = query(mln, db, case.queries, **params)
    assert_same(inf.results, ref.probs, what=what)
    lz = inf.stats['log_partition']
    assert abs(lz - ref.log_partition) <= TOL * max(1.0, abs(ref.log_partition)), (lz, ref.log_partition)
    return inf


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
@settings(max_examples=100, **REPRODUCIBLE)
@given(case=cases(soft_connectives=True))
def test_fallback_splits_soft_formulas_exactly(route, case):
    """With fallback=True, non-conjunctive soft formulas are split into disjoint
    DNF conjunctions: still equal to the oracle on every route."""
    inf = _equals_oracle(case, 'FastExact (split) vs oracle', route=route, fallback=True)
    if inf is None:
        return
    soft_connective = [
        line
        for line in case.mln_text.splitlines()
        if not line.endswith('.')
        and any(c in line for c in (' v ', ' => ', '!(', ' <=> '))
        and float(line.split(' ')[0]) != 0
    ]
    assert inf.stats.get('split_formulas', 0) == len(soft_connective), (inf.stats, soft_connective)


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
@settings(max_examples=200, **REPRODUCIBLE)
@given(case=cases(definition=True))
def test_definitions_are_eliminated_exactly(route, case):
    """Hard definitions ``dfn(x) <=> phi`` (eliminated where dfn occurs nowhere
    else, kept as forbidden terms otherwise): still equal to the oracle,
    queries on the defined atoms included."""
    _equals_oracle(case, 'FastExact (definitions) vs oracle', route=route)


def test_generator_covers_the_space():
    """The strategy does produce every ingredient the property is about."""
    seen = {
        k: False
        for k in (
            'functional',
            'soft',
            'hard',
            'hard_or',
            'huge',
            'negated',
            'evidence_false',
            'ground_query',
            'pred_query',
        )
    }

    @settings(max_examples=150, deadline=None, derandomize=True, database=None)
    @given(case=cases())
    def probe(case):
        m, d = case.mln_text, case.db_text
        seen['functional'] |= '!)' in m or '!,' in m
        seen['soft'] |= '?)' in m or '?,' in m
        seen['hard'] |= any(line.endswith('.') for line in m.splitlines())
        seen['hard_or'] |= any(line.endswith('.') and ' v ' in line for line in m.splitlines())
        seen['huge'] |= any(
            line.split(' ')[0].replace('.', '', 1).isdigit() and float(line.split(' ')[0]) >= 700
            for line in m.splitlines()
            if line and line[0].isdigit()
        )
        seen['negated'] |= '!p' in m
        seen['evidence_false'] |= '\n!p' in '\n' + d
        seen['ground_query'] |= '(' in case.queries
        seen['pred_query'] |= any('(' not in q for q in case.queries.split(','))

    probe()
    assert all(seen.values()), seen
