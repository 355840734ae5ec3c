"""Calibrated weights: the success query as a fitted logistic regression.

The thesis's weights ``c + ln(count)`` (section 4.3) make the success query
(listing 4.30) overconfident: each of a designator's property pairs counts the
same task again, and a failure seen with fewer pairs loses by ``exp(-c)``.
This module gives the task MLN weights under which the same query, answered
exactly by FastExact, is a multinomial logistic regression of the failure on
the designators' property pairs, fitted by maximum a-posteriori estimation
with a Gaussian prior.  docs/calibrated-weights.md has the derivation; in
short, for a goal ``g`` = (task name, goal pattern), a failure ``F`` (``" "``
for success) and a feature ``f`` = (goal-parameter key, property pair)::

    w(g, F, f) = c + ln n(g, f) + theta(g, F, f)      (listing 4.26's formula)
    w(g, F)    = c + b(g, F)                           (name ^ failure ^ goalPattern)

for *every* failure ``F`` seen with ``g`` and every feature ``f`` seen with
``g``, where ``n(g, f)`` counts ``f`` over all outcomes.  Given a task's goal
and designators, ``c + ln n(g, f)`` is the same for every ``F`` and cancels,
so ``P(F | designators) = softmax_F(b(g, F) + sum_f x_f theta(g, F, f))``
with ``x_f`` the number of times the task has feature ``f``; ``theta`` and
``b`` maximise::

    sum over tasks t of g:  log P(F_t | x_t)  -  |theta|^2 / (2 sigma^2)

(the intercepts ``b`` have no prior; their sum is fixed at 0, which the
likelihood does not see).  Queries that fix the failure (completion, expected
objects) keep the closed form's structure: ``b`` cancels, ``c`` still
separates formulas with experience from those without, and
``ln n + theta`` ranks within them.

The objective is strictly convex in every identified direction, so its
optimum is unique: a fit warm-started from the previous parameters when
episodes arrive ends where a fit of all episodes at once does, to the
solver's tolerance (:data:`memory_builder.logistic.GRADIENT_TOLERANCE`).  Goals without new tasks keep
their parameters.

    >>> from memory_builder.training import Example
    >>> from memory_builder.mln_design import TasklessFormula
    >>> mug = ("?OBJ", TasklessFormula(("object.AT", "table"), ("object.TYPE", "MUG")))
    >>> cup = ("?OBJ", TasklessFormula(("object.AT", "table"), ("object.TYPE", "CUP")))
    >>> examples = {Example("GRASP", " ", " ", (mug,)): 3, Example("GRASP", " ", "FAILED", (mug,)): 1,
    ...             Example("GRASP", " ", " ", (cup,)): 1, Example("GRASP", " ", "FAILED", (cup,)): 1}
    >>> p = fit_goal(examples, prior_variance=1e6)
    >>> logit = lambda f: p[(" ", f)] + p[(" ", None)] - p[("FAILED", f)] - p[("FAILED", None)]
    >>> round(logit(mug), 4), round(logit(cup), 4)  # ln 3 and ln 1: the frequencies
    (1.0986, 0.0)
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Mapping

import numpy as np

from . import logistic
from .memory_schema import DEFAULT_PRIOR_VARIANCE
from .mln_design import GoalFormula, TaskFormula
from .training import Example, Feature

#: (failure, feature) -> theta of one goal; feature None: the intercept.
GoalParameters = dict[tuple[str, Feature | None], float]
Goal = tuple[str, str]


def check_prior_variance(value: float) -> float:
    """``value`` as a float if it can be a prior's variance, else ValueError."""
    try:
        variance = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"the prior variance must be a number, not {value!r}") from None
    if not (0 < variance < math.inf):
        raise ValueError(f"the prior variance must be positive and finite, not {value!r}")
    return variance


def goal_of(item: TaskFormula | GoalFormula | Example) -> Goal:
    """Return the (task name, goal pattern) a formula or example belongs to."""
    return item.name, item.goal_pattern


def _problem(examples: Mapping[Example, int], classes: list[str], features: list[Feature]) -> logistic.Problem:
    """Return the rows of one goal: distinct examples, weighted by count."""
    column = {f: j for j, f in enumerate(features)}
    row_of = {F: k for k, F in enumerate(classes)}
    items = sorted(examples.items())
    entries: Counter = Counter()
    for i, (example, _) in enumerate(items):
        for f in example.features:
            entries[(i, column[f])] += 1
    return logistic.Problem(
        entries, [n for _, n in items], [row_of[e.failure] for e, _ in items], len(classes), len(features)
    )


def fit_goal(
    examples: Mapping[Example, int],
    prior_variance: float = DEFAULT_PRIOR_VARIANCE,
    start: Mapping[tuple[str, Feature | None], float] | None = None,
) -> GoalParameters:
    """Return theta and intercept (feature None) of one goal's examples, optionally warm-started.

    The examples are all of the same goal.
    """
    classes = sorted({e.failure for e in examples})
    features: list = sorted({f for e in examples for f in e.features})
    if len(classes) == 1:  # one outcome: the likelihood is constant, the prior puts theta at 0
        return {(classes[0], f): 0.0 for f in [*features, None]}
    problem = _problem(examples, classes, features)
    start = start or {}
    columns = [*features, None]
    x0 = np.array([start.get((F, f), 0.0) for F in classes for f in columns])
    try:
        theta = logistic.fit(problem, np.full(len(features), 1.0 / prior_variance), x0)
    except ArithmeticError:
        raise ArithmeticError(f"the calibrated fit of {goal_of(next(iter(examples)))} did not converge") from None
    return {(F, f): float(theta[k, j]) for k, F in enumerate(classes) for j, f in enumerate(columns)}


def fit(
    examples: Mapping[Example, int],
    prior_variance: float = DEFAULT_PRIOR_VARIANCE,
    previous: Mapping[TaskFormula | GoalFormula, float] | None = None,
    stale: set[Goal] | None = None,
) -> dict[TaskFormula | GoalFormula, float]:
    """Return theta of every formula of the calibrated task MLN.

    ``previous`` (the parameters before new episodes arrived) warm-starts the
    fit; goals not in ``stale`` keep their previous parameters (None: refit all).
    """
    previous = previous or {}
    by_goal: dict[Goal, dict[Example, int]] = defaultdict(dict)
    for example, n in examples.items():
        by_goal[goal_of(example)][example] = n
    old: dict[Goal, GoalParameters] = defaultdict(dict)
    for f, value in previous.items():
        feature = (f.parameter, f.properties) if isinstance(f, TaskFormula) else None
        old[goal_of(f)][(f.failure, feature)] = value
    out: dict[TaskFormula | GoalFormula, float] = {}
    for goal in sorted(by_goal):
        if stale is not None and goal not in stale and goal in old:
            parameters = old[goal]
        else:
            parameters = fit_goal(by_goal[goal], prior_variance, old.get(goal))
        name, pattern = goal
        for (failure, feature), value in parameters.items():
            if feature is None:
                out[GoalFormula(name, failure, pattern)] = value
            else:
                out[TaskFormula(name, failure, pattern, *feature)] = value
    return out


def feature_counts(task_counts: Mapping[TaskFormula, int]) -> Counter:
    """n(g, f): how often each (goal, feature) occurs, over all outcomes."""
    counts: Counter = Counter()
    for f, n in task_counts.items():
        counts[(f.name, f.goal_pattern, f.parameter, f.properties)] += n
    return counts


def weights(
    parameters: Mapping[TaskFormula | GoalFormula, float], task_counts: Mapping[TaskFormula, int], constant: float
) -> dict[TaskFormula | GoalFormula, float]:
    """Return the weights of the calibrated task MLN: ``c + ln n(g, f) + theta(g, F, f)`` for every formula.

    Every goal formula gets ``c + b(g, F)`` (the ``c`` keeps the failures of
    other goals, which have no formula here, ``exp(-c)``-unlikely for a
    designator the memory knows nothing of).
    """
    n = feature_counts(task_counts)
    return {
        f: constant + math.log(n[(f.name, f.goal_pattern, f.parameter, f.properties)]) + theta
        if isinstance(f, TaskFormula)
        else constant + theta
        for f, theta in parameters.items()
    }
