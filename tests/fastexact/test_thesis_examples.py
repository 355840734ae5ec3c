"""FastExact (thesis chapter 5) on the thesis's own examples and on the cases
its original implementation got wrong.

Every expected value comes from :mod:`oracle` (equation 2.5 evaluated by
log-space enumeration over pracmln's world space), from a closed form derived
in the test, or from pracmln's EnumerationAsk where its weights are moderate.
"""

import json
import math
import zipfile

import pracmln_fastexact

import numpy as np
import pytest
from pracmln import MLN, Database

from memory_builder.mln_design import PREDICATES as FINAL_DESIGN
from tests.helpers import pracmln_examples as examples
from tests.helpers.fe_support import TOL, assert_same, enumeration_ask, make_db, make_mln, query
from tests.helpers.oracle import oracle

STATS_KEYS = {'route', 'components', 'ground_formulas', 'combinations', 'log_partition'}


def check_stats(inf, expected_log_partition=None):
    stats = inf.stats
    assert set(stats) >= STATS_KEYS, 'missing stats keys: %s' % (STATS_KEYS - set(stats))
    assert stats['route'] in ('combinations', 'enumeration', 'mixed')
    for key in ('components', 'ground_formulas', 'combinations'):
        assert isinstance(stats[key], (int, np.integer)) and stats[key] >= 0, (key, stats[key])
    assert math.isfinite(stats['log_partition'])
    if expected_log_partition is not None:
        assert abs(stats['log_partition'] - expected_log_partition) <= TOL * max(1.0, abs(expected_log_partition)), (
            stats['log_partition'],
            expected_log_partition,
        )
    return stats


# --------------------------------------------------------------------------- listing 5.1 / 5.2 / 5.5

LISTING_5_1 = '''
name(task, name!)
success(task)
designatorHash(designator, designatorHash!)
designatorProperty(designator, propertyKey, propertyValue!)

name={"ACHIEVE", "PERFORM"}

40.0 success(?t) ^ designatorHash(?d, "a3f") ^ designatorProperty(?d, "TYPE", "MUG")
40.69 !success(?t) ^ designatorHash(?d, "a3f") ^ designatorProperty(?d, "TYPE", "MUG")
40.0 success(?t) ^ designatorHash(?d, "4e7") ^ designatorProperty(?d, "TYPE", "APPLE")
'''


def test_listing_5_1_success_probability():
    """Listings 5.1 + 5.2: P(success(T) | designatorProperty(D,"TYPE","MUG")).

    The thesis estimates e^40/(e^40.69 + e^40) = 0.334.  Exactly, the two worlds
    with designatorHash(D,"4e7") (no formula true) add 1 each:
    (e^40 + 1)/(e^40 + e^40.69 + 2)."""
    mln = make_mln(LISTING_5_1)
    db = make_db(mln, 'task = {T}\ndesignatorProperty(D,"TYPE","MUG")\n')
    ref = oracle(mln, db, 'success(T)')
    exact = (math.exp(40) + 1) / (math.exp(40) + math.exp(40.69) + 2)
    assert abs(ref.probs['success(T)'] - exact) < 1e-12
    inf = query(mln, db, 'success(T)')
    assert_same(inf.results, ref.probs)
    assert round(inf.results['success(T)'], 3) == 0.334
    assert_same(inf.results, enumeration_ask(mln, db, 'success(T)'))
    check_stats(inf, ref.log_partition)


def test_listing_5_5_advanced_success_query():
    """Listing 5.5: three designators, only D2 can be an "a3f" mug."""
    mln = make_mln(LISTING_5_1)
    db = make_db(
        mln,
        'task = {T}\n'
        'designatorHash(D1,"4e7")\ndesignatorProperty(D2,"TYPE","MUG")\n'
        'designatorHash(D3,"a3f")\ndesignatorProperty(D3,"TYPE","APPLE")\n',
    )
    ref = oracle(mln, db, 'success')
    inf = query(mln, db, 'success')
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, 'success'))
    check_stats(inf, ref.log_partition)


# --------------------------------------------------------------------------- listing 5.3 / table 5.1

LISTING_5_3 = '''
foo(x)
bar(y)
baz(y,z)

40.0 foo(?v) ^ bar(?w)
40.0 !foo(?v)
40.0 baz(?v, ?w) ^ bar(?v)
'''
LISTING_5_4 = 'x = {a, b}\ny = {0}\nz = {alpha}\nfoo(a)\n'


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
def test_listing_5_3_routes_agree_with_table_5_1(route):
    """Listings 5.3/5.4 (z = alpha for α): table 5.1 lists the 8 worlds; summing its
    rows gives Z = 2 + 2e^40 + 2e^80 + 2e^120 and the numerator of foo(b)
    (rows 5-8) 2 + e^80 + e^120.  Every route must give exactly that."""
    mln = make_mln(LISTING_5_3)
    db = make_db(mln, LISTING_5_4)
    e = math.exp
    z = 2 + 2 * e(40) + 2 * e(80) + 2 * e(120)
    expected = {
        'foo(b)': (2 + e(80) + e(120)) / z,
        'bar(0)': (2 * e(80) + 2 * e(120)) / z,
        'baz(0,alpha)': (1 + e(40) + e(80) + 2 * e(120)) / z,
    }
    ref = oracle(mln, db, 'foo(b),bar,baz')
    assert_same(ref.probs, expected, tol=1e-12)
    inf = query(mln, db, 'foo(b),bar,baz', route=route)
    assert_same(inf.results, expected)
    stats = check_stats(inf, math.log(z))
    if route != 'auto':
        assert stats['route'] == route


def test_routes_agree_on_functional_predicates():
    """route='enumeration' and route='combinations' on the same MLN with (soft)
    functional blocks and a hard formula give the same marginals and ln Z."""
    mln = make_mln('''
        at(obj, place!)
        holds(agent, obj?)
        hot(place)
        1.5 at(?o, Oven) ^ hot(Oven)
        -0.7 holds(?a, ?o) ^ at(?o, Fridge)
        2.0 holds(?a, Cup)
        !hot(Fridge).
    ''')
    db = make_db(mln, 'obj = {Cup, Pot}\nplace = {Oven, Fridge, Sink}\nagent = {Robot, Human}\n!at(Pot,Sink)\n')
    ref = oracle(mln, db, 'at,holds,hot')
    a = query(mln, db, 'at,holds,hot', route='enumeration')
    b = query(mln, db, 'at,holds,hot', route='combinations')
    assert_same(a.results, ref.probs, what='enumeration route')
    assert_same(b.results, ref.probs, what='combinations route')
    assert a.stats['route'] == 'enumeration' and b.stats['route'] == 'combinations'
    check_stats(a, ref.log_partition)
    check_stats(b, ref.log_partition)


# --------------------------------------------------------------------------- listing 2.5

PIZZA = '''
ComputerScienceStudent(human)
Likes(human, meal)
6.197 ComputerScienceStudent(s) ^ Likes(s, Pizza)
4.000 ComputerScienceStudent(s) ^ !Likes(s, Pizza)
9.794 !ComputerScienceStudent(s) ^ Likes(s, Pizza)
9.794 !ComputerScienceStudent(s) ^ !Likes(s, Pizza)
'''
PIZZA_DB = 'human = {Marc, Svenja}\nmeal = {Pizza}\nComputerScienceStudent(Marc)\n'


def test_listing_2_5_pizza():
    """Listing 2.5, section 2.4.4: P(Likes(Marc,Pizza) | CS(Marc)) = 0.89998
    (the thesis rounds to 0.9).  StandardGrammar."""
    mln = make_mln(PIZZA, grammar='StandardGrammar')
    db = make_db(mln, PIZZA_DB)
    ref = oracle(mln, db, 'Likes')
    inf = query(mln, db, 'Likes')
    assert abs(inf.results['Likes(Marc,Pizza)'] - 0.89998) < 5e-6
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, 'Likes'))
    check_stats(inf, ref.log_partition)


def test_direct_use_without_mlnquery():
    """``FastExact(mrf, queries).run().results`` on a grounded MRF (listing 2.5)."""
    mln = make_mln(PIZZA, grammar='StandardGrammar')
    db = make_db(mln, PIZZA_DB)
    mrf = mln.materialize(db).ground(db)
    inf = pracmln_fastexact.FastExact(mrf, ['Likes(Marc,Pizza)', 'ComputerScienceStudent']).run()
    ref = oracle(mln, db, ['Likes(Marc,Pizza)', 'ComputerScienceStudent'])
    assert_same(inf.results, ref.probs)
    assert inf.results['ComputerScienceStudent(Marc)'] == pytest.approx(1.0, abs=TOL)


def test_independent_parts_are_components():
    """Two sub-MLNs sharing no atom (and two humans in listing 2.5) factor into
    independent components; stats report them."""
    mln = make_mln('''
        p(d)
        q(d)
        r(e)
        s(e)
        1.2 p(?x) ^ q(?x)
        -0.4 r(?y) ^ !s(?y)
    ''')
    db = make_db(mln, 'd = {A}\ne = {B}\n')
    ref = oracle(mln, db, 'p,q,r,s')
    inf = query(mln, db, 'p,q,r,s')
    assert_same(inf.results, ref.probs)
    assert check_stats(inf, ref.log_partition)['components'] >= 2
    pizza = make_mln(PIZZA, grammar='StandardGrammar')
    pdb = make_db(pizza, 'human = {Marc, Svenja}\nmeal = {Pizza}\n')
    assert query(pizza, pdb, 'Likes').stats['components'] >= 2


# --------------------------------------------------------------------------- hard disjunction


def test_hard_disjunction_is_not_counted_twice():
    """Hard ``a(x) v b(x)`` with one constant: worlds (1,0), (0,1), (1,1) remain,
    P(a(X)) = 2/3.  The thesis's code split the hard formula into the DNF terms
    a(X) and b(X), counted the world (1,1) twice and got 0.717.  No fallback:
    hard formulas are split into *disjoint* DNF terms by FastExact."""
    mln = make_mln('a(dom)\nb(dom)\na(?x) v b(?x).\n')
    db = make_db(mln, 'dom = {X}\n')
    inf = query(mln, db, 'a,b')
    assert abs(inf.results['a(X)'] - 2 / 3) <= TOL
    assert abs(inf.results['b(X)'] - 2 / 3) <= TOL
    check_stats(inf, math.log(3))


def test_hard_implication_with_soft_conjunctions():
    """Hard ``a => b`` (DNF !a v b, overlapping terms) next to soft conjunctions."""
    mln = make_mln('a(dom)\nb(dom)\nc(dom)\na(?x) => b(?x).\n1.3 a(?x) ^ c(?x)\n-2 b(?x) ^ !c(?x)\n')
    db = make_db(mln, 'dom = {X, Y}\n!c(Y)\n')
    ref = oracle(mln, db, 'a,b,c')
    inf = query(mln, db, 'a,b,c')
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, 'a,b,c'))
    check_stats(inf, ref.log_partition)


# --------------------------------------------------------------------------- tweety (pracmln example)


def test_tweety_matches_enumeration_ask():
    """pracmln's tweety example with its own query.conf (tweety-noisyor.mln,
    query1.db, all non-evidence atoms queried; a hard biimplication with a
    disjunction and a hard implication): FastExact must equal EnumerationAsk to
    1e-9 (the thesis's implementation was off by 0.008)."""
    path = examples.project('tweety')
    with zipfile.ZipFile(path) as z:
        conf = json.loads(z.read('query.conf'))
    assert (conf['mln'], conf['db'], conf['queries']) == ('tweety-noisyor.mln', 'query1.db', '')
    mln = MLN.load(path + ':' + conf['mln'], grammar=conf['grammar'], logic=conf['logic'])
    db = Database.load(mln, path + ':' + conf['db'])[0]
    expected = enumeration_ask(mln, db, conf['queries'])
    assert len(expected) == 7
    inf = query(mln, db, conf['queries'])
    assert_same(inf.results, expected)
    ref = oracle(mln, db, conf['queries'])
    assert_same(inf.results, ref.probs)
    check_stats(inf, ref.log_partition)


def _meals_expected(mln_text: str, names: dict) -> dict:
    """P(consumesAnyIn) and P(usesAnyIn) of meals' query1.db in closed form.

    The example is a Bayesian network written as an MLN: each CPT row is a
    conjunction with weight logx(p) (pracmln's logx(0) is -100).  Given a
    person's name, the meal (Breakfast) and takesPartIn, each food g is an
    independent group: consumesAnyIn(p,g) with weights wc, and for every
    utensil u usesAnyForIn(p,u,g) with weights wu depending on consumesAnyIn.
    usesAnyIn(p,u) is true iff some usesAnyForIn(p,u,g) is (a hard
    definition), so P(usesAnyIn) = 1 - prod_g (1 - P(usesAnyForIn(p,u,g)))."""
    from pracmln.mln.util import logx

    weight = {}
    for line in mln_text.splitlines():
        if line.startswith('logx('):
            value, formula = line[len('logx(') :].split(') ', 1)
            weight[formula.strip()] = logx(float(value))
    domain = {
        line.split(' = ')[0]: line.split('{')[1].rstrip('}').split(', ')
        for line in mln_text.splitlines()
        if ' = {' in line
    }
    foods, utensils = domain['objType_g'], domain['domutensilT']
    expected = {}
    for person, name in names.items():
        tail = ' ^ name(p,%s) ^ mealT(m,Breakfast) ^ takesPartIn(p,m)' % name

        def w(formula, tail=tail):
            return math.exp(weight.get(formula + tail, 0.0))

        log_none = {u: 0.0 for u in utensils}  # ln P(no usesAnyForIn(p,u,g) for any g)
        for g in foods:
            sign = {1: '', 0: '!'}
            uses = {
                (u, c, x): w('%susesAnyForIn(p,%s,%s,m) ^ %sconsumesAnyIn(p,%s,m)' % (sign[x], u, g, sign[c], g))
                for u in utensils
                for c in (0, 1)
                for x in (0, 1)
            }
            mass = {
                c: w('%sconsumesAnyIn(p,%s,m)' % (sign[c], g))
                * math.prod(uses[u, c, 1] + uses[u, c, 0] for u in utensils)
                for c in (0, 1)
            }
            expected['consumesAnyIn(%s,%s,M)' % (person, g)] = mass[1] / (mass[0] + mass[1])
            for u in utensils:
                used = sum(mass[c] * uses[u, c, 1] / (uses[u, c, 1] + uses[u, c, 0]) for c in (0, 1)) / (
                    mass[0] + mass[1]
                )
                log_none[u] += math.log1p(-used)
        for u in utensils:
            expected['usesAnyIn(%s,%s,M)' % (person, u)] = -math.expm1(log_none[u])
    return expected


@pytest.mark.slow
@pytest.mark.xdist_group(examples.MEALS)
def test_meals_definitions_make_it_countable():
    """pracmln's meals example with its query.conf (query1.db; consumesAnyIn
    and usesAnyIn for three persons at one meal): 19,591 formulas over ~450
    open atoms, far beyond any enumeration.  FastExact eliminates the 27 hard
    definitions usesAnyIn(p,u,m) <=> EXIST g usesAnyForIn(p,u,g,m), and its
    answers equal the closed form of the Bayesian network the MLN encodes."""
    path = examples.project('meals')
    with zipfile.ZipFile(path) as z:
        conf = eval(z.read('query.conf').decode())  # pracmln reads it with eval, too
        mln_text = z.read('mlns/' + conf['mln']).decode()
    assert (conf['mln'], conf['db'], conf['queries']) == ('meals_any_for.mln', 'query1.db', 'consumesAnyIn,usesAnyIn')
    mln, dbs = examples.load(path, conf['mln'], conf['db'], conf['grammar'], conf['logic'])
    inf = query(mln, dbs[0], conf['queries'])
    assert inf.stats['definitions'] == 27, inf.stats
    expected = _meals_expected(mln_text, {'P1': 'Anna', 'P2': 'Bert', 'P3': 'Dorothy'})
    assert len(expected) == 3 * (13 + 9)
    assert_same(inf.results, expected)


# --------------------------------------------------------------------------- large weights (final design)

FINAL_DESIGN_PREDICATES = "\n".join(FINAL_DESIGN) + "\n"  # listing 4.25

# training designators (type, location type, location name), tables 7.1/7.2; the
# first one twice, so its formulas have count 2
TRAINING = [
    ('MUG', 'Drawer', 'drawer_island_left_upper'),
    ('MUG', 'Drawer', 'drawer_island_left_upper'),
    ('MUG', 'Dishwasher', 'drawer_sinkblock_dishwasher'),
    ('APPLE', 'CounterTop', 'kitchen_island_counter_top'),
]
KEYS = ('object.TYPE', 'object.AT::location.ON', 'object.AT::location.NAME')


def final_design_mln(c):
    """Listing 4.26: one conjunction per pair of properties of a training
    designator, weight c + ln(count) (section 4.3)."""
    counts = {}
    for designator in TRAINING:
        props = list(zip(KEYS, designator))
        for i in range(len(props)):
            for j in range(i + 1, len(props)):
                pair = (props[j], props[i])
                counts[pair] = counts.get(pair, 0) + 1
    lines = [FINAL_DESIGN_PREDICATES]
    for ((k0, v0), (k1, v1)), n in counts.items():
        lines.append(
            '%.12f name(?t,"ACHIEVE") ^ failure(?t," ") ^ goalPattern(?t,"OBJECT-IN-HAND ?OBJ") '
            '^ goalParameter(?d,?t) ^ goalParameterKey(?d,"?OBJ") '
            '^ designatorProperty(?dp0,?d) ^ propertyKey(?dp0,"%s") ^ propertyValue(?dp0,"%s") '
            '^ designatorProperty(?dp1,?d) ^ propertyKey(?dp1,"%s") ^ propertyValue(?dp1,"%s")'
            % (c + math.log(n), k0, v0, k1, v1)
        )
    return make_mln('\n'.join(lines))


LISTING_4_31_EVIDENCE = '''
name(Task,"ACHIEVE")
failure(Task," ")
goalPattern(Task,"OBJECT-IN-HAND ?OBJ")
goalParameter(Designator,Task)
goalParameterKey(Designator,"?OBJ")
designatorProperty(MugProperty,Designator)
propertyKey(MugProperty,"object.TYPE")
propertyValue(MugProperty,"MUG")
designatorProperty(OtherProperty,Designator)
propertyKey(OtherProperty,"object.AT::location.ON")
'''


@pytest.mark.parametrize('c', [710, 800])
def test_large_weights_final_design(c):
    """Listing 4.31 (complete the ON value of a mug) on a final-design MLN
    (listings 4.25/4.26) with c = 710 and 800.  A world's weight sum exceeds
    ln(max float) = 709.78, so EnumerationAsk (which sums numpy.exp values)
    gets inf/inf = NaN; FastExact must stay finite and exact.  Closed form:
    only the Drawer (count 2) and Dishwasher (count 1) values make a formula
    true, every other value of propertyValue(OtherProperty, .) weighs 1."""
    mln = final_design_mln(c)
    db = make_db(mln, LISTING_4_31_EVIDENCE)
    ref = oracle(mln, db, 'propertyValue')
    inf = query(mln, db, 'propertyValue')
    assert all(math.isfinite(p) for p in inf.results.values())
    assert_same(inf.results, ref.probs)
    check_stats(inf, ref.log_partition)
    assert len(ref.probs) == 2 * 8  # 2 property objects x 8 values
    others = 8 - 2  # values that make no formula true
    drawer = 2 / (3 + others * math.exp(-c))  # = 2e^c / (2e^c + e^c + others)
    assert abs(inf.results['propertyValue(OtherProperty,"Drawer")'] - drawer) <= TOL
    assert abs(inf.results['propertyValue(OtherProperty,"Dishwasher")'] - drawer / 2) <= TOL
    enum = enumeration_ask(mln, db, 'propertyValue')
    assert any(math.isnan(p) for p in enum.values()), enum


# --------------------------------------------------------------------------- huge world space


def test_billion_worlds_closed_form():
    """12 objects, each with a functional colour (10 values) and shape (5 values):
    50^12 = 2.4e20 worlds, answered without enumeration.  Per object the formula
    ``1.5 colour(o,Red) ^ shape(o,Round)`` gives Z_o = e^1.5 + 49, or e^1.5 + 9
    once shape(o,Round) is evidence, or 1 * 10 once shape(o,Square) is."""
    colours = ['Red', 'Green', 'Blue', 'Black', 'White', 'Grey', 'Pink', 'Cyan', 'Gold', 'Teal']
    shapes = ['Round', 'Square', 'Flat', 'Tall', 'Long']
    objs = ['O%d' % i for i in range(12)]
    mln = make_mln('colour(obj,col!)\nshape(obj,sh!)\n1.5 colour(?o,Red) ^ shape(?o,Round)\n')
    db = make_db(
        mln,
        'obj = {%s}\ncol = {%s}\nsh = {%s}\nshape(O0,Round)\nshape(O1,Square)\n'
        % (', '.join(objs), ', '.join(colours), ', '.join(shapes)),
    )
    inf = query(mln, db, 'colour(O0,Red),colour(O1,Red),colour(O5,Red),colour(O5,Blue),shape(O7,Round)')
    e = math.exp(1.5)
    expected = {
        'colour(O0,Red)': e / (e + 9),
        'colour(O1,Red)': 0.1,
        'colour(O5,Red)': (e + 4) / (e + 49),
        'colour(O5,Blue)': 5 / (e + 49),
        'shape(O7,Round)': (e + 9) / (e + 49),
    }
    assert_same(inf.results, expected)
    check_stats(inf, 10 * math.log(e + 49) + math.log(e + 9) + math.log(10))


# --------------------------------------------------------------------------- factoring, queries, evidence


def test_untouched_atoms_get_uniform_marginals():
    """Atoms no ground formula mentions are uniform over their variable's values:
    1/2 (plain), 1/3 (functional, 3 values), 1/4 (soft functional, 3 values + none)."""
    mln = make_mln('''
        p(obj)
        col(obj, colour!)
        own(obj, human?)
        3.0 p(A) ^ col(A, Red) ^ own(A, Marc)
    ''')
    db = make_db(mln, 'obj = {A, B}\ncolour = {Red, Green, Blue}\nhuman = {Marc, Svenja, Ida}\n')
    inf = query(mln, db, 'p(B),col(B,Green),own(B,Ida)')
    assert_same(inf.results, {'p(B)': 0.5, 'col(B,Green)': 1 / 3, 'own(B,Ida)': 0.25})
    ref = oracle(mln, db, 'p,col,own')
    assert_same(query(mln, db, 'p,col,own').results, ref.probs)


def test_formula_queries_and_several_queries():
    """Queries given as formulas (ground and with variables) and several at once
    (``MLNQuery(queries='f1,f2,pred')``), as EnumerationAsk expands them."""
    mln = make_mln(PIZZA, grammar='StandardGrammar')
    db = make_db(mln, 'human = {Marc, Svenja}\nmeal = {Pizza}\n!Likes(Svenja,Pizza)\n')
    q = (
        'Likes(Marc,Pizza) ^ ComputerScienceStudent(Marc),!ComputerScienceStudent(h),'
        'Likes(Marc,Pizza) v ComputerScienceStudent(Svenja),Likes'
    )
    ref = oracle(mln, db, q)
    inf = query(mln, db, q)
    assert len(ref.probs) == 6
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, q))


def test_negative_evidence():
    """Negative evidence literals, including one that removes a value of a functional block."""
    mln = make_mln('''
        likes(human, meal!)
        cs(human)
        2.0 cs(?h) ^ likes(?h, Pizza)
        1.0 !cs(?h) ^ likes(?h, Salad)
    ''')
    db = make_db(
        mln,
        'human = {Marc, Svenja}\nmeal = {Pizza, Salad, Soup}\n!cs(Svenja)\n!likes(Marc,Pizza)\n!likes(Svenja,Soup)\n',
    )
    ref = oracle(mln, db, 'likes,cs')
    inf = query(mln, db, 'likes,cs')
    assert inf.results['likes(Marc,Pizza)'] == pytest.approx(0.0, abs=TOL)
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, 'likes,cs'))
    check_stats(inf, ref.log_partition)


def test_soft_functional_block_may_be_all_false():
    """Section 2.4.7: a soft-functional block (``?``) may have no true atom.
    Evidence making all atoms of B1's block false is valid; B2's block keeps
    the "none" value (1 of 3 values)."""
    mln = make_mln('''
        rider(bike, human?)
        fast(bike)
        1.0 rider(?b, Marc) ^ fast(?b)
        0.5 rider(?b, Svenja)
    ''')
    db = make_db(mln, 'bike = {B1, B2}\nhuman = {Marc, Svenja}\n!rider(B1,Marc)\n!rider(B1,Svenja)\n')
    ref = oracle(mln, db, 'rider,fast')
    inf = query(mln, db, 'rider,fast')
    assert_same(inf.results, ref.probs)
    assert inf.results['rider(B1,Marc)'] == pytest.approx(0.0, abs=TOL)
    e = math.exp
    assert inf.results['rider(B2,Marc)'] == pytest.approx((1 + e(1)) / (2 + 2 * e(0.5) + 1 + e(1)), abs=TOL)
    assert_same(inf.results, enumeration_ask(mln, db, 'rider,fast'))


# --------------------------------------------------------------------------- non-conjunctive soft formulas

SOFT_DISJUNCTION = 'a(dom)\nb(dom)\nc(dom)\n1.5 a(?x) v b(?x)\n0.8 a(?x) ^ c(?x)\n'


def test_soft_disjunction_raises_not_conjunctive():
    """A soft formula that is no conjunction of literals is outside chapter 5's
    algorithm: without fallback FastExact refuses it and names the formula."""
    mln = make_mln(SOFT_DISJUNCTION)
    db = make_db(mln, 'dom = {X, Y}\n')
    with pytest.raises(pracmln_fastexact.NotConjunctiveError) as err:
        query(mln, db, 'a', fallback=False)
    msg = str(err.value)
    assert 'a(' in msg and 'b(' in msg and ' v ' in msg, msg


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
def test_soft_disjunction_with_fallback_is_exact(route):
    """fallback=True splits each ground ``a v b`` into the disjoint conjunctions
    ``a`` and ``!a ^ b`` of weight 1.5 and answers exactly on any route."""
    mln = make_mln(SOFT_DISJUNCTION)
    db = make_db(mln, 'dom = {X, Y}\nc(Y)\n')
    ref = oracle(mln, db, 'a,b,c')
    inf = query(mln, db, 'a,b,c', fallback=True, route=route)
    assert_same(inf.results, ref.probs)
    assert_same(inf.results, enumeration_ask(mln, db, 'a,b,c'))
    stats = check_stats(inf, ref.log_partition)
    assert stats['fallback'] and stats['split_formulas'] == 1, stats
    assert stats['ground_formulas'] == 2 * 2 + 2, stats  # a v b split in two, for X and Y; a ^ c


def test_hard_formula_violated_by_evidence():
    """Evidence contradicting a hard formula has no world (equation 2.5 is 0/0):
    FastExact raises pracmln's SatisfiabilityException.  (pracmln's own
    EnumerationAsk answers this very case with P(p0(C)) = 1.0: its grounder drops
    the ground hard formula that the evidence decides, so the check never sees it.)"""
    from pracmln.mln.errors import SatisfiabilityException

    mln = make_mln('p0(d0)\np1(d0)\n!p0(C).\n1.0 p0(?x) ^ p1(?x)\n')
    db = make_db(mln, 'd0 = {C}\np0(C)\n')
    with pytest.raises(SatisfiabilityException):
        query(mln, db, 'p0,p1')


@pytest.mark.parametrize('route', ['auto', 'combinations', 'enumeration'])
def test_hub_atom_is_conditioned_not_enumerated(route):
    """``1.0 p(?x) ^ q(C0)`` over 40 constants: every ground formula shares
    q(C0), so combinations (2^40) and class enumeration (2^41 states) are both
    exponential; conditioning on q(C0) splits the rest into 40 independent
    components.  P(q(C0)) = (1+e)^n / ((1+e)^n + 2^n)."""
    n = 40
    mln = make_mln('p(d)\nq(e)\n1.0 p(?x) ^ q("C0")\n')
    db = make_db(mln, 'd = {%s}\ne = {"C0"}\n' % ', '.join('"X%d"' % i for i in range(n)))
    inf = query(mln, db, 'q', route=route)
    expected = (1 + math.e) ** n / ((1 + math.e) ** n + 2**n)
    assert inf.results['q("C0")'] == pytest.approx(expected, abs=1e-12)
    assert inf.stats['conditioned'] >= 1 and inf.stats['route'] == ('enumeration' if route == 'auto' else route)


def test_soft_evidence_is_refused_clearly():
    """A degree of truth under FirstOrderLogic cannot be counted (pracmln's own
    EnumerationAsk fails on it too); FastExact says so and names the value."""
    from pracmln_fastexact.worldspace import UnsupportedEvidence

    mln = make_mln('a(d)\nb(d)\n1.5 a(?x) ^ b(?x)\n')
    db = make_db(mln, 'd = {"X"}\n0.7 a("X")\n')
    with pytest.raises(UnsupportedEvidence, match="0.7"):
        query(mln, db, 'b')
