"""Closed-form weights against pracmln's own learner and world count
(thesis 4.3 and appendix A)."""

from __future__ import annotations

import math
from collections import Counter

import pytest
from pracmln import MLN, Database, MLNLearn

from memory_builder.designator import Designator
from memory_builder.mln_design import PREDICATES, TaskFormula, task_database, task_formula
from memory_builder.training import property_pairs
from memory_builder.weights import ConstantCheck, choose_constant, log_world_count, merge_weight, weight

MUG = Designator("object", (("TYPE", "MUG"),))
PAIR = Designator("object", (("TYPE", "CUP"), ("COLOR", "RED")))
#: a single-property designator, a parameterless task and a thesis pair, counts 3, 2, 1
COUNTS = Counter(
    {
        TaskFormula("A", " ", "X ?OBJ", "?OBJ", property_pairs(MUG)[0]): 3,
        TaskFormula("B", "F", " ", " ", property_pairs(None)[0]): 2,
        TaskFormula("A", " ", "X ?OBJ", "?OBJ", property_pairs(PAIR)[0]): 1,
    }
)


def _mln(counts) -> MLN:
    mln = MLN(logic="FirstOrderLogic", grammar="PRACGrammar")
    for predicate in PREDICATES:
        mln << predicate
    for formula in counts:
        mln << f"0 {task_formula(formula)}"
    return mln


def _databases(mln, counts) -> list[Database]:
    dbs = []
    for formula, n in counts.items():
        for _ in range(n):
            db = Database(mln)
            for atom in task_database(formula):
                db << atom
            dbs.append(db)
    return dbs


@pytest.mark.slow
def test_log_likelihood_learner_agrees_with_c_plus_ln_count():
    mln = _mln(COUNTS)
    learned = MLNLearn(mln=mln, db=_databases(mln, COUNTS), method="LL", multicore=False, verbose=False).run()
    weights = [float(f.weight) for f in learned.formulas]
    closed = [weight(n, 0.0) for n in COUNTS.values()]
    # weights are determined up to the additive constant c
    for (w1, c1), (w2, c2) in zip(zip(weights, closed), zip(weights[1:], closed[1:])):
        assert w1 - w2 == pytest.approx(c1 - c2, abs=1e-3)
    assert min(weights) > 5  # the learner pushes c up: exp(c) >> worlds


def test_world_count_matches_pracmln_grounding():
    mln = _mln(COUNTS)
    (db,) = _databases(mln, Counter({next(iter(COUNTS)): 1}))
    worlds = sum(1 for _ in mln.ground(db).iterallworlds())
    assert math.log(worlds) == pytest.approx(log_world_count(COUNTS))


@pytest.mark.slow
def test_every_formula_is_true_in_the_same_number_of_worlds_and_exclusive():
    mln = _mln(COUNTS)
    (db,) = _databases(mln, Counter({next(iter(COUNTS)): 1}))
    mrf = mln.ground(db)
    true_in = Counter()
    for _, world in mrf.iterallworlds():
        truths = [f.idx for f in mrf.itergroundings() if f(world) == 1]
        assert len(truths) <= 1  # condition 3 (and at most one grounding)
        true_in.update(truths)
    assert len(set(true_in.values())) == 1 and len(true_in) == len(COUNTS)  # condition 4, t = 2
    assert set(true_in.values()) == {2}


def test_constant_choice_and_check():
    assert choose_constant(5.0) == math.ceil(5.0 + math.log(1e6))
    assert choose_constant(0.0) == 14.0  # ln(1e6) = 13.8
    assert ConstantCheck(20.0, 5.0).ok and not ConstantCheck(8.0, 5.0).ok
    assert "VIOLATED" in ConstantCheck(8.0, 5.0).message()


def test_merge_weight_is_adding_counts():
    assert merge_weight(weight(2, 30), weight(5, 30), 30) == pytest.approx(weight(7, 30))
