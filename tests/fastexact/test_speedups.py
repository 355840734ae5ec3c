"""pracmln_fastexact.materialize: the one-copy ``MLN.materialize`` gives the
same MLN as pracmln's own, on pracmln's examples, on a final-design memory and
on generated MLNs with and without formula templates."""

from __future__ import annotations

import os
import zipfile

import pracmln_fastexact  # noqa: F401  (installs the patch)
from pracmln_fastexact import formula_builders as builders
from pracmln_fastexact import speedups as fast

import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from pracmln import MLN, Database
from pracmln.logic.common import Logic
from pracmln.mln.database import parse_db
from pracmln.utils import locs

from tests.fastexact.test_thesis_examples import LISTING_4_31_EVIDENCE, final_design_mln
from tests.helpers import pracmln_examples as examples


def describe(mln: MLN) -> dict:
    """Everything a materialised MLN holds, comparable across copies (for each
    formula node: its type, its state, and whether it belongs to ``mln``)."""

    def value(v):
        if isinstance(v, Logic.Formula):
            return node(v)
        if isinstance(v, (list, tuple)):
            return [value(x) for x in v]
        return v

    def node(n):
        state = sorted((k, value(v)) for k, v in vars(n).items() if k != '_mln')
        return type(n).__qualname__, n.mln is mln, state

    return dict(
        predicates=[(type(p).__qualname__, str(p), p.name, list(p.argdoms)) for p in mln.iterpreds()],
        domains={k: list(v) for k, v in mln.domains.items()},
        domain_decls=list(mln.domain_decls),
        formulas=[(f.idx, str(f), node(f)) for f in mln.formulas],
        weights=list(mln.weights),
        fixweights=list(mln.fixweights),
        unique_templvars=list(mln._unique_templvars),
        vars=dict(mln.vars),
        probreqs=[str(p) for p in mln.probreqs],
        fuzzypreds=list(mln.fuzzypreds),
        materialized=mln._materialized,
    )


def assert_same_materialization(mln: MLN, *dbs: Database) -> MLN:
    expected = fast.ORIGINAL(mln, *dbs)
    got = mln.materialize(*dbs)
    assert got is not mln
    assert describe(got) == describe(expected)
    return got


def example_projects():
    """Each pracmln example project with the MLN and database its query.conf names
    (vegetarians' names a database it does not hold: its first one)."""
    for name in sorted(os.listdir(locs.examples)):
        path = os.path.join(locs.examples, name, name + '.pracmln')
        if os.path.exists(path):
            with zipfile.ZipFile(path) as z:
                conf = eval(z.read('query.conf').decode())  # pracmln reads it with eval, too
                dbs = sorted(m[4:] for m in z.namelist() if m.startswith('dbs/'))
            db = conf['db'] if conf['db'] in dbs else dbs[0]
            marks = [pytest.mark.slow] if name in ("meals", "object-recognition", "vegetarians") else []
            if name == "meals":
                marks.append(pytest.mark.xdist_group(examples.MEALS))
            yield pytest.param(path, conf, db, id=name, marks=marks)


#: the examples the one-copy path leaves to pracmln's materialize (they have existentials)
HANDED_OVER = {"hmm.pracmln", "meals.pracmln"}


def test_the_patch_is_installed():
    assert MLN.materialize is fast.materialize


@pytest.mark.parametrize('path,conf,dbname', list(example_projects()))
def test_pracmln_examples(path, conf, dbname, monkeypatch):
    """Each example is materialised as pracmln does: by the one-copy path, or
    handed to pracmln's own (hmm's and meals' existentials), whose result is returned."""
    grammar, logic = conf.get('grammar', 'PRACGrammar'), conf.get('logic', 'FirstOrderLogic')
    mln, dbs = examples.load(path, conf['mln'], dbname, grammar, logic)
    before = describe(mln)
    handed_over = []
    original = fast.ORIGINAL
    monkeypatch.setattr(fast, 'ORIGINAL', lambda *a: handed_over.append(original(*a)) or handed_over[-1])
    got = mln.materialize(dbs[0])
    assert bool(handed_over) == (os.path.basename(path) in HANDED_OVER)
    if handed_over:
        assert len(handed_over) == 1 and handed_over[0] is got and got is not mln
    else:
        assert got is not mln
        assert describe(got) == describe(original(mln, dbs[0]))
    assert describe(mln) == before  # materialising copies (the loaded MLN is shared)


def test_final_design_memory_takes_the_fast_path(monkeypatch):
    mln = final_design_mln(40.0)
    db = parse_db(mln, LISTING_4_31_EVIDENCE)[0]
    before = describe(mln)
    expected = describe(fast.ORIGINAL(mln, db))

    def not_called(*args):
        raise AssertionError('fell back to pracmln')

    monkeypatch.setattr(fast, 'ORIGINAL', not_called)
    got = mln.materialize(db)
    assert describe(got) == expected
    assert describe(mln) == before  # the source MLN is untouched
    got.weight(0, 99.0)  # and independent of the copy
    got.formulas[0].children[0].args[0] = '?changed'
    assert describe(mln) == before


def test_templates_go_to_pracmln(monkeypatch):
    mln = MLN(grammar='StandardGrammar')
    mln << 'p(dom)'
    mln << 'q(dom,dom)'
    mln << '1.0 p(+x) ^ q(x,A)'
    mln << '2.0 *p(x) v q(B,x)'
    db = parse_db(mln, 'p(C)\n')[0]
    calls = []
    original = fast.ORIGINAL
    monkeypatch.setattr(fast, 'ORIGINAL', lambda *a: calls.append(1) or original(*a))
    got = mln.materialize(db)
    assert calls == [1]
    assert len(got.formulas) == 3 + 2  # one variant per value of x, two for the '*'
    assert describe(got) == describe(original(mln, db))


# --------------------------------------------------------------------------- generated MLNs

ARGS = {'p': 1, 'q': 2, 'r': 1}


@st.composite
def literals(draw, templates):
    pred = draw(st.sampled_from(sorted(ARGS)))
    terms = ['x', 'y', 'A', 'B'] + (['+x', '+y'] if templates else [])
    args = [draw(st.sampled_from(terms)) for _ in range(ARGS[pred])]
    sign = draw(st.sampled_from(['', '!'] + (['*'] if templates else [])))
    return sign + '%s(%s)' % (pred, ','.join(args))


def formulas(other_nodes: bool):
    """Formulas of literals and connectives (materialised by the fast path) or,
    with ``other_nodes``, also templates, existentials and equalities (left
    to pracmln)."""
    leaf = literals(other_nodes)
    if other_nodes:
        leaf = st.one_of(leaf, st.sampled_from(['(q(x,y) ^ !(x = y))', '(q(x,A) ^ (x = y))']))
    wrap = ['!(%s)'] + (['EXIST y (q(x,y) ^ %s)'] if other_nodes else [])
    return st.recursive(
        leaf,
        lambda sub: st.one_of(
            st.tuples(sub, st.sampled_from([' ^ ', ' v ', ' => ', ' <=> ']), sub).map(lambda t: '(%s%s%s)' % t),
            *[sub.map(lambda f, w=w: w % f) for w in wrap],
        ),
        max_leaves=4,
    )


@st.composite
def weighted_formulas(draw):
    strategy = formulas(other_nodes=draw(st.booleans()))
    return draw(
        st.lists(st.tuples(strategy, st.sampled_from(['1.5', '-0.7', 'log(2)', 'hard'])), min_size=1, max_size=4)
    )


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True, database=None)
@given(weighted_formulas(), st.lists(st.sampled_from(['p(A)', '!q(A,B)', 'r(C)', 'q(B,D)']), max_size=3))
def test_generated_mlns(weighted, evidence):
    mln = MLN(grammar='StandardGrammar')
    mln << 'p(dom)'
    mln << 'q(dom,dom)'
    mln << 'r(dom)'
    try:
        for formula, weight in weighted:
            mln << (formula + '.' if weight == 'hard' else '%s %s' % (weight, formula))
        db = parse_db(mln, '\n'.join(evidence) + '\n')[0]
        fast.ORIGINAL(mln, db)
    except Exception:
        assume(False)  # not a valid MLN for pracmln itself
    assert_same_materialization(mln, db)


# --------------------------------------------------------------------------- grounding the MRF


def describe_mrf(mrf) -> dict:
    """The ground atoms, variables and evidence of an MRF, comparable across MRFs."""
    return dict(
        atoms=[(a.idx, str(a), type(a.args).__name__, a.mln is mrf.mln) for a in mrf.gndatoms],
        by_idx=sorted((i, str(a)) for i, a in mrf._gndatoms_by_idx.items()),
        variables=[
            (v.idx, v.name, type(v).__qualname__, [a.idx for a in v.gndatoms], v.mrf is mrf) for v in mrf.variables
        ],
        by_atom=sorted((i, v.name) for i, v in mrf._variables_by_gndatomidx.items()),
        evidence=list(mrf.evidence),
        domains={k: list(v) for k, v in mrf.domains.items()},
    )


GROUND_MLN = 'p(dom)\nq(dom,dom)\nf(dom,val!)\ns(dom,val?)\nr(other)\n'


@settings(max_examples=100, deadline=None, derandomize=True, database=None)
@given(
    st.lists(st.sampled_from(['p(A)', '!q(A,B)', 'q(B,B)', 'f(A,U)', '!f(B,U)', 's(A,V)', '!s(B,V)']), unique=True),
    st.sampled_from(['', 'dom = {A, B, C}\n', 'val = {U, V, W}\n']),
    st.lists(st.sampled_from(['1.0 p(?x) ^ q(?x,?y)', '2.0 f(?x,?v) ^ s(?x,?v)', '-1.5 q(A,?y) ^ p(?y)']), min_size=1),
)
def test_ground_makes_the_mrf_pracmln_makes(evidence, domains, formulas):
    """The MRF of the one-pass ``MLN.ground`` -- atoms, their indices and
    argument tuples, variables, evidence -- is pracmln's, or it fails as
    pracmln's does (a predicate whose domain has no constant, ``r``, has no
    atom in either)."""
    mln = MLN(grammar='PRACGrammar')
    mln << GROUND_MLN
    for formula in formulas:
        mln << formula
    db = (parse_db(mln, domains + '\n'.join(evidence) + '\n') or [Database(mln)])[0]
    materialized = mln.materialize(db)
    got = outcome(lambda: describe_mrf(fast.ground(materialized, db)))
    assert got == outcome(lambda: describe_mrf(fast.ORIGINAL_GROUND(materialized, db)))  # or the same error


def test_ground_of_the_final_design_is_pracmln_s():
    mln = final_design_mln(40.0)
    db = parse_db(mln, LISTING_4_31_EVIDENCE)[0]
    materialized = mln.materialize(db)
    assert describe_mrf(materialized.ground(db)) == describe_mrf(fast.ORIGINAL_GROUND(materialized, db))


# --------------------------------------------------------------------------- formula weights


def outcome(fn):
    try:
        return 'ok', fn()
    except Exception as e:  # the same failure, too
        return 'error', type(e).__name__


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    st.one_of(
        st.floats(allow_nan=False, allow_infinity=False, width=64).map(repr),
        st.integers(-(10**20), 10**20).map(str),
        st.floats(-1e6, 1e6, allow_nan=False).map(lambda w: '%.6e' % w),
        st.floats(-1e6, 1e6, allow_nan=False).map(lambda w: '%.10f' % w),
        st.sampled_from(
            [
                '-0',
                '+0',
                '0.0',
                '-0.0',
                '007.5',
                '012',
                '00',
                '.5',
                '5.',
                '1_000',
                '+1e-3',
                'log(0.9)',
                '-log(2)',
                'inf',
                '-inf',
                '1.5e',
                ' 1.5',
                '$w',
                'domSize(dom)',
            ]
        ),
        st.floats(-800, 800, allow_nan=False),
    )
)
def test_weights_as_pracmln_evaluates_them(weight):
    """Each weight, as text or number, gets the value (or the error) that
    pracmln's eval-based ``_materialize_weights`` gives it."""
    mln = MLN(grammar='StandardGrammar')
    mln << 'p(dom)'
    mln << '$w = 1.25'
    mln << '1.0 p(A)'
    db = parse_db(mln, 'p(B)\n')[0]

    def weights(fn):
        mrf = mln.materialize(db).ground(db)
        mrf.mln.weights[0] = weight
        fn(mrf)
        return repr(mrf.formulas[0].weight)

    assert outcome(lambda: weights(fast.materialize_weights)) == outcome(lambda: weights(fast.ORIGINAL_WEIGHTS))


# --------------------------------------------------------------------------- evidence

SET_EVIDENCE_MLN = 'p(dom)\nf(dom,val!)\ns(dom,val?)\n1.0 p(?x) ^ f(?x,?v) ^ s(?x,?v)\n'


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    st.lists(
        st.sampled_from(
            [
                'p(A)',
                '!p(A)',
                'f(A,U)',
                '!f(A,U)',
                '!f(A,V)',
                'f(B,V)',
                's(A,U)',
                '!s(A,U)',
                '!s(A,V)',
                's(B,W)',
                '!s(B,W)',
            ]
        ),
        max_size=5,
        unique=True,
    ),
    st.data(),
)
def test_set_evidence_as_pracmln(evidence, data):
    """Setting evidence the MRF may or may not hold already -- whole variable
    values (as ``Inference`` re-asserts them) or single atoms, true, false,
    booleans or contradicting -- leaves the same evidence, or raises the same
    error, as pracmln's ``set_evidence``."""
    mln = MLN(grammar='PRACGrammar')
    mln << SET_EVIDENCE_MLN
    values = data.draw(st.sampled_from(['U, V, W', 'U, V, W, X', 'U, V', 'U']))  # block sizes 1-4
    evidence = [e for e in evidence if ',' not in e or e.rstrip(')')[-1] in values]
    db = parse_db(mln, f'dom = {{A, B}}\nval = {{{values}}}\n' + '\n'.join(evidence) + '\n')[0]
    try:
        mrf = mln.materialize(db).ground(db)
    except Exception:
        assume(False)  # contradictory evidence: pracmln refuses the database
    start = list(mrf._evidence)
    variable = data.draw(st.sampled_from(mrf.variables))
    whole = data.draw(st.booleans())
    if whole:
        values = [v for _, v in variable.itervalues(mrf.evidence)]
        assume(values)
        atomvalues = variable.value2dict(data.draw(st.sampled_from(values)))
    else:
        atom = data.draw(st.sampled_from(variable.gndatoms))
        atomvalues = {str(atom): data.draw(st.sampled_from([0, 1, True, False]))}

    def run(fn):
        mrf._evidence = list(start)
        given = dict(atomvalues)
        result = outcome(lambda: fn(mrf, given))
        return result, list(mrf._evidence), given

    assert run(fast.set_evidence) == run(fast.ORIGINAL_SET_EVIDENCE)
    mrf._evidence = list(start)
    copy = fast.evidence_dicti(mrf)
    assert copy == fast.ORIGINAL_EVIDENCE_DICTI(mrf) and copy is not fast.evidence_dicti(mrf)


@settings(max_examples=200, deadline=None, derandomize=True, database=None)
@given(
    st.lists(st.sampled_from([None, 0, 1, True, False, 0.5]), min_size=1, max_size=5),
    st.sampled_from(['dict', 'list', 'view', 'none']),
)
def test_mutex_valuecount_as_pracmln(pattern, form):
    """The values a functional block can take under any evidence -- none,
    some atoms fixed, one true, two true, all false, a degree of truth; as a
    dict, a list or the evidence view -- are counted as pracmln counts them,
    or refused with the same error."""
    mln = MLN(grammar='PRACGrammar')
    mln << 'f(dom,val!)'
    mln << '1.0 f(?x,?v)'  # a formula keeps the predicate in the materialised MLN
    values = ', '.join(f'V{i}' for i in range(len(pattern)))
    db = parse_db(mln, f'dom = {{A}}\nval = {{{values}}}\n')[0]
    mrf = mln.materialize(db).ground(db)
    (variable,) = mrf.variables
    evidence = [None] * len(mrf.gndatoms)
    for atom, value in zip(variable.gndatoms, pattern):
        evidence[atom.idx] = value
    given = {
        'dict': dict(enumerate(evidence)),
        'list': evidence,
        'view': fast.EvidenceView(evidence),
        'none': None,
    }[form]

    def count(fn):
        try:
            return 'ok', fn(variable, given)
        except Exception as exc:
            return 'error', type(exc).__name__, str(exc)

    assert count(fast.mutex_valuecount) == count(fast.ORIGINAL_MUTEX_VALUECOUNT)


# --------------------------------------------------------------------------- MLNs of chosen formulas (formula_builders)

CONJUNCTIONS = st.lists(
    st.tuples(
        st.lists(
            st.tuples(st.sampled_from(sorted(ARGS)), st.lists(st.sampled_from(['?x', '?y', 'A', 'B']), min_size=2)),
            min_size=2,
            max_size=4,
        ),
        st.floats(-5, 5, allow_nan=False),
    ),
    min_size=0,
    max_size=5,
)


def _template() -> MLN:
    mln = MLN(grammar='PRACGrammar')
    mln << 'p(dom)'
    mln << 'q(dom,dom)'
    mln << 'r(dom)'
    return mln


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(CONJUNCTIONS)
def test_with_formulas_is_adding_them_and_materialising(chosen):
    """``with_formulas`` of prototypes made by ``conjunction_of_atoms`` is the MLN
    that pracmln's own literals, ``MLN.formula`` and ``materialize`` give; the
    prototypes keep their text and are attached to it, and attaching them to
    another MLN (reversed) gives that one's formulas and weights."""
    chosen = [([(p, args[: ARGS[p]]) for p, args in atoms], w) for atoms, w in chosen]
    template = _template()
    slow = template.copy()
    logic = slow.logic
    for atoms, w in chosen:
        slow.formula(logic.conjunction([logic.lit(False, p, list(a), mln=slow) for p, a in atoms], mln=slow), weight=w)
    domains = {'dom': ['A', 'B', 'C']}
    slow.domains.update((k, list(v)) for k, v in domains.items())
    expected = fast.ORIGINAL(slow, Database(slow))
    prototypes = [builders.conjunction_of_atoms(template, atoms) for atoms, _ in chosen]
    before = [str(f) for f in prototypes]
    got = builders.with_formulas(template, prototypes, [w for _, w in chosen], domains)
    assert describe(got) == describe(expected)
    assert [str(f) for f in prototypes] == before
    assert all(f.mln is got and f.idx == i for i, f in enumerate(prototypes))
    weights = [w for _, w in chosen]
    again = builders.with_formulas(template, prototypes[::-1], weights[::-1], domains)
    assert [(str(f), f.weight) for f in again.formulas] == [(str(f), w) for f, w in zip(prototypes, weights)][::-1]


def test_conjunction_of_atoms_refuses_what_the_mln_does_not_declare():
    with pytest.raises(ValueError, match="does not fit"):
        builders.conjunction_of_atoms(_template(), [('p', ['A', 'B']), ('r', ['A'])])
    with pytest.raises(ValueError, match="does not fit"):
        builders.conjunction_of_atoms(_template(), [('s', ['A']), ('r', ['A'])])
    with pytest.raises(ValueError, match="at least two"):
        builders.conjunction_of_atoms(_template(), [('r', ['A'])])


def test_copy_formula_ties_a_parsed_query_to_another_mln():
    template, other = _template(), _template()
    query = template.logic.parse_formula('q(A,?y) ^ !p(?y)')
    copied = builders.copy_formula(query, other)
    assert str(copied) == str(query) and copied.mln is other and query.mln is template
    assert all(child.mln is other for child in copied.children)
