"""Back-off weights: success estimates that use every level of a designator (beyond the thesis).

The final design (thesis 4.6) has one formula per *pair* of a designator's
properties.  Under the closed form (section 4.3) a property that does not
matter splits the tasks into sparse pairs, and nothing falls back to the
single property that does matter (thesis section 8).  The back-off weights
answer the success query (listing 4.30) with a multinomial logistic
regression of the outcome on every level of the designator -- the goal
(task name and goal pattern), each single property, each pair -- whose
shrinkage is learned from the training data alone by empirical Bayes.
docs/success-estimates.md has the derivation; in short, for a goal ``g``
and outcome ``F`` (``" "`` for success)::

    P(F | designators) = softmax_F( b(g,F) + sum over singles s: theta(g,F,s) + sum over pairs f: theta(g,F,f) )

Every feature ``j`` (a goal-parameter key with one property, or with a pair)
belongs to a *group*: the parameter key and property key of a single, the
parameter key and both property keys of a pair.  The prior on the slopes of
group ``k`` is ``N(0, 1 / alpha_k)``, and ``alpha_k`` maximises the marginal
likelihood of the goal's tasks (MacKay's evidence approximation, "Bayesian
interpolation", 1992; the automatic relevance determination of Neal and
MacKay), with the Laplace approximation of the posterior restricted to one
``K x K`` block per feature (``K`` outcomes).  At the optimum

    alpha_k = gamma_k / |theta_k|^2,   gamma_k = sum over j in k of (K - alpha_k tr Sigma_j)

(MacKay's fixed point).  Iterating it creeps towards an irrelevant group's
``alpha = infinity`` only slowly, so each step instead sets every
``alpha_k`` to the maximum of the group's evidence given the current fit
(:func:`_most_evident`, after Tipping and Faul's fast marginal likelihood,
2003), from ``alpha = 1`` until no ``log alpha`` moves by more than
:data:`EVIDENCE_TOLERANCE`, the MAP slopes refitted at each step
(:mod:`memory_builder.logistic`).  A property on which the outcome
does not depend gets ``alpha -> infinity`` (capped at :data:`ALPHA_MAX`)
and its slopes vanish: it costs almost nothing.  A pair seen rarely is
shrunk towards 0, so the estimate falls back to its parts.  Two features
that occur in exactly the same tasks cannot be told apart by any data; the
lower level keeps the slope (a pair in every task that has one of its
properties; a single in every task of the goal, like the intercept).
Numbers are binned first (:mod:`memory_builder.binning`).

The fit of a goal always starts cold and is a deterministic function of the
goal's task examples, so learning episodes one at a time gives the weights
learned at once exactly (not only to a tolerance).

The MLN that answers it.  Every formula of an outcome ``F`` is weighted by a
*base* shared by all outcomes plus ``theta'(F, j) = theta(F, j) - theta(" ", j)``,
the slope relative to success (the softmax does not change when every
outcome's slope of a feature moves alike).  The base of a pair formula is
the closed form's success weight, ``c + ln n(g, " ", f)``, or 0 if the pair
never succeeded; of a single formula ``c`` if it ever succeeded, else 0; of
a goal formula ``c``, so that the failures of other goals, which have no
formula here, stay ``exp(-c)``-unlikely even for a designator the memory
knows nothing of.  In the success query the bases are the same for every
outcome of the goal and cancel, which leaves the regression; in a completion or an expected-objects query,
which fix the outcome to success, the success formulas are the closed
form's (the singles add the same ``c`` to every candidate with experience),
so completions rank as under the closed form.

    >>> from collections import Counter
    >>> from memory_builder.training import Example
    >>> from memory_builder.mln_design import TasklessFormula as Pair
    >>> mug = ("?OBJ", Pair(("object.AT", "table"), ("object.TYPE", "MUG")))
    >>> cup = ("?OBJ", Pair(("object.AT", "table"), ("object.TYPE", "CUP")))
    >>> tasks = Counter({Example("GRASP", " ", " ", (mug,)): 30, Example("GRASP", " ", "FAILED", (mug,)): 10,
    ...                  Example("GRASP", " ", " ", (cup,)): 10, Example("GRASP", " ", "FAILED", (cup,)): 30})
    >>> fit = fit_goal(tasks)
    >>> round(fit.probability(" ", [mug]), 3), round(fit.probability(" ", [cup]), 3)  # near 3/4 and 1/4
    (0.727, 0.273)
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from . import logistic
from .binning import PLACEHOLDERS, Bins
from .mln_design import NO_FAILURE, UNSEEN_FAILURE, GoalFormula, Property, SingleFormula, TaskFormula, TasklessFormula
from .training import Example, Feature

#: The precision of a group's prior stays within these (1/alpha is its variance).
ALPHA_MIN, ALPHA_MAX = 1e-4, 1e8
#: The evidence iteration stops when no log alpha moves by more than this, or after EVIDENCE_STEPS.
EVIDENCE_TOLERANCE = 1e-4
EVIDENCE_STEPS = 500
#: the gradient norm each evidence step fits to (the last fit: logistic.GRADIENT_TOLERANCE)
STEP_TOLERANCE = 1e-6

Goal = tuple[str, str]
#: A regression feature: (parameter key, single property) or (parameter key, property pair).
Column = tuple[str, Property | TasklessFormula]
#: A group of features sharing one prior: ("single", parameter, key) or ("pair", parameter, key, key).
Group = tuple[str, ...]
BackoffFormula = TaskFormula | SingleFormula | GoalFormula


def goal_of(item: BackoffFormula | Example) -> Goal:
    """Return the (task name, goal pattern) a formula or example belongs to."""
    return item.name, item.goal_pattern


def task_properties(features: Iterable[Feature]) -> dict[str, tuple[Property, ...]]:
    """Return the properties of each goal parameter of a task, sorted.

    They are read back from its pair features (placeholders left out).
    """
    found: dict[str, set[Property]] = defaultdict(set)
    for parameter, pair in features:
        found[parameter].update(p for p in pair if p not in PLACEHOLDERS)
    return {parameter: tuple(sorted(props)) for parameter, props in found.items()}


def columns_of(example: Example, bins: Bins) -> Counter:
    """Return the regression features of one task, numbers binned, with their counts."""
    out: Counter = Counter()
    for parameter, props in task_properties(example.features).items():
        out.update((parameter, p) for p in bins.properties(props))
    for parameter, pair in example.features:
        if PLACEHOLDERS.isdisjoint(pair):
            binned = bins.pair(pair)
            if binned is not None:
                out[(parameter, binned)] += 1
    return out


def observations(examples: Mapping[Example, int]) -> Counter:
    """``(key, value, (task, pattern, outcome)) -> count`` of every learned property: what the bins are cut from."""
    out: Counter = Counter()
    for example, n in examples.items():
        label = (example.name, example.goal_pattern, example.failure)
        for props in task_properties(example.features).values():
            for key, value in props:
                out[(key, value, label)] += n
    return out


def group_of(column: Column) -> Group:
    """Return the group of a feature column: its parameter key and the property key(s) of its single or pair."""
    parameter, what = column
    if isinstance(what, TasklessFormula):
        return ("pair", parameter, what.first[0], what.second[0])
    return ("single", parameter, what[0])


@dataclass
class GoalFit:
    """The fitted back-off model of one goal."""

    classes: list[str]
    #: b(F), summing to 0
    intercepts: dict[str, float]
    #: theta(F, j) of every feature kept as a column
    slopes: dict[tuple[str, Column], float] = field(default_factory=dict)
    #: 1 / alpha of every group of the goal
    variances: dict[Group, float] = field(default_factory=dict)

    def logits(self, columns: Iterable[Column]) -> dict[str, float]:
        """Return every class's logit: its intercept plus its slopes of ``columns``."""
        chosen = list(columns)
        return {F: self.intercepts[F] + sum(self.slopes.get((F, j), 0.0) for j in chosen) for F in self.classes}

    def probability(self, outcome: str, features: Sequence[Feature], bins: Bins | None = None) -> float:
        """P(outcome) for a task with these pair features (as :class:`Example` holds them)."""
        columns = columns_of(Example("", "", "", tuple(features)), bins or Bins())
        logits = self.logits(j for j, n in columns.items() for _ in range(n))
        top = max(logits.values())
        total = sum(math.exp(v - top) for v in logits.values())
        return math.exp(logits[outcome] - top) / total if outcome in logits else 0.0


def _kept_columns(rows: list[tuple[Counter, str, int]]) -> list[Column]:
    """Return the features that some data can tell apart from a lower level (module docstring)."""
    tasks = sum(n for _, _, n in rows)
    seen: Counter = Counter()
    for columns, _, n in rows:
        for j in columns:
            seen[j] += n
    kept = []
    for j, count in sorted(seen.items(), key=lambda item: repr(item[0])):
        parameter, what = j
        if isinstance(what, TasklessFormula):
            if any(seen.get((parameter, p)) == count for p in what):
                continue  # in exactly the tasks of one of its properties
        elif count == tasks:
            continue  # in every task: the intercept's column
        kept.append(j)
    return kept


def fit_goal(examples: Mapping[Example, int], bins: Bins | None = None) -> GoalFit:
    """Return the back-off model of one goal's examples (all of one goal), from a cold start."""
    bins = bins or Bins()
    classes = sorted({e.failure for e in examples})
    rows = [(columns_of(e, bins), e.failure, n) for e, n in sorted(examples.items())]
    columns = _kept_columns(rows)
    groups = sorted({group_of(j) for j in columns})
    if len(classes) == 1:  # one outcome: the likelihood is constant, the prior puts every slope at 0
        return _one_sided(GoalFit(classes, {classes[0]: 0.0}, {}, {g: 1.0 / ALPHA_MAX for g in groups}), examples)
    index = {j: i for i, j in enumerate(columns)}
    entries: Counter = Counter()
    for r, (found, _, _) in enumerate(rows):
        for j, x in found.items():
            if j in index:
                entries[(r, index[j])] += x
    label = {F: k for k, F in enumerate(classes)}
    problem = logistic.Problem(
        entries, [n for *_, n in rows], [label[F] for _, F, _ in rows], len(classes), len(columns)
    )
    position = {g: i for i, g in enumerate(groups)}
    member = np.array([position[group_of(j)] for j in columns], int)
    alpha = np.ones(len(groups))
    theta = None
    for _ in range(EVIDENCE_STEPS):
        theta = logistic.fit(problem, alpha[member], theta, STEP_TOLERANCE)
        if not len(groups):
            break
        new = _most_evident(problem.likelihood_blocks(theta), theta[:, :-1], alpha, member)
        moved = float(np.max(np.abs(np.log(new) - np.log(alpha))))
        alpha = new
        if moved < EVIDENCE_TOLERANCE:
            break
    theta = logistic.fit(problem, alpha[member], theta)
    fitted = GoalFit(
        classes,
        {F: float(theta[k, -1]) for k, F in enumerate(classes)},
        {(F, j): float(theta[k, i]) for k, F in enumerate(classes) for j, i in index.items()},
        {g: float(1.0 / a) for g, a in zip(groups, alpha)},
    )
    return _one_sided(fitted, examples)


def _one_sided(found: GoalFit, examples: Mapping[Example, int]) -> GoalFit:
    """Give a goal that never failed, or never succeeded, the side it has not shown.

    This is what Laplace's rule of succession does: after ``n`` tasks, all on one
    side, the other side has probability ``1 / (n + 2)``.  It is one more
    outcome with an intercept only (:data:`~memory_builder.mln_design.UNSEEN_FAILURE`
    for a goal that never failed, success for one that never succeeded), set
    against the goal's intercepts: ``log sum exp(b) - ln(n + 1)``.  Without it
    the regression has nothing to set against the one side and the estimate is
    1 (or ``exp(-c)``), which a plan cannot trust after a handful of tasks.
    A goal with both sides is returned as it is.

    >>> fit = _one_sided(GoalFit([" "], {" ": 0.0}), {Example("GRASP", " ", " ", ()): 5})
    >>> round(fit.probability(" ", []), 4), round(6 / 7, 4)
    (0.8571, 0.8571)
    """
    succeeded = NO_FAILURE in found.classes
    if succeeded and len(found.classes) > 1:
        return found
    unseen = UNSEEN_FAILURE if succeeded else NO_FAILURE
    n = sum(examples.values())
    seen = np.array([found.intercepts[F] for F in found.classes])
    intercept = float(np.logaddexp.reduce(seen)) - math.log(n + 1)
    return GoalFit(
        sorted([*found.classes, unseen]), {**found.intercepts, unseen: intercept}, found.slopes, found.variances
    )


#: log10 of the precisions the evidence is first evaluated at (then refined between grid points)
_GRID = np.linspace(math.log10(ALPHA_MIN), math.log10(ALPHA_MAX), 121)


def _evidence(h: np.ndarray, q2: np.ndarray, starts: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Return twice the log evidence of each group at precisions ``alpha`` (one column each), up to a constant.

    The evidence is ``sum over its directions of log(a / (a + h)) + q^2 / (a + h)``;
    the directions sorted by group, each group's first at ``starts``.
    """
    a = alpha[None, :]
    terms = np.log(a / (a + h[:, None])) + q2[:, None] / (a + h[:, None])
    return np.add.reduceat(terms, starts, axis=0)


def _most_evident(blocks: np.ndarray, slopes: np.ndarray, alpha: np.ndarray, member: np.ndarray) -> np.ndarray:
    """Return each group's precision of largest marginal likelihood, the other groups as they are.

    This is Tipping and Faul's fast marginal likelihood (2003) for groups
    of ``K``-outcome features.  In the eigenbasis of feature ``j``'s likelihood
    block, direction ``i`` with curvature ``h`` adds ``log(a / (a + h)) +
    q^2 / (a + h)``, where ``q = (h + alpha_j) u_i . theta_j`` is its score at
    the current fit; MacKay's fixed point is where the sum's derivative
    vanishes.  The maximum is found on a grid of precisions and refined by
    bisection of the derivative between the grid's neighbours; a group whose
    evidence is largest at the grid's top is pruned (:data:`ALPHA_MAX`).
    """
    h, vectors = np.linalg.eigh(blocks)
    h = np.maximum(h, 0.0)
    along = np.einsum("jki,kj->ji", vectors, slopes)  # u_i . theta_j
    q2 = ((h + alpha[member][:, None]) * along) ** 2
    rows = np.repeat(member, h.shape[1])
    order = np.argsort(rows, kind="stable")
    rows, h, q2 = rows[order], h.ravel()[order], q2.ravel()[order]
    starts = np.searchsorted(rows, np.arange(len(alpha)))  # every group has a feature
    grid = 10.0**_GRID
    best = _evidence(h, q2, starts, grid).argmax(axis=1)
    out = grid[best].copy()
    ends = np.append(starts[1:], len(rows))
    for g in np.flatnonzero((best > 0) & (best < grid.size - 1)):
        mine_h, mine_q2 = h[starts[g] : ends[g]], q2[starts[g] : ends[g]]
        low, high = _GRID[best[g] - 1], _GRID[best[g] + 1]
        for _ in range(40):  # the derivative in log alpha changes sign once between the neighbours of a maximum
            middle = (low + high) / 2
            a = 10.0**middle
            slope = float(np.sum(mine_h / (a + mine_h) - a * mine_q2 / (a + mine_h) ** 2))
            low, high = (middle, high) if slope > 0 else (low, middle)
        out[g] = 10.0 ** ((low + high) / 2)
    out[best == grid.size - 1] = ALPHA_MAX
    return out


@dataclass
class Parameters:
    """What the memory stores of the back-off fit.

    That is ``theta'`` (relative to success, :func:`relative`) per formula, the
    intercepts per goal formula, and the prior variance of every group per goal.
    """

    slopes: dict[TaskFormula | SingleFormula, float] = field(default_factory=dict)
    intercepts: dict[GoalFormula, float] = field(default_factory=dict)
    variances: dict[tuple[Goal, Group], float] = field(default_factory=dict)

    def goals(self) -> set[Goal]:
        """Return the goals these parameters have intercepts for."""
        return {goal_of(f) for f in self.intercepts}

    def without(self, goals: set[Goal]) -> Parameters:
        """Return these parameters without those of ``goals``."""
        return Parameters(
            {f: v for f, v in self.slopes.items() if goal_of(f) not in goals},
            {f: v for f, v in self.intercepts.items() if goal_of(f) not in goals},
            {k: v for k, v in self.variances.items() if k[0] not in goals},
        )


def relative(goal: Goal, fit: GoalFit) -> Parameters:
    """Return a goal's fit as formula parameters: slopes and intercepts minus success's, zeros left out.

    Every fit has success (:func:`_one_sided`).
    """
    name, pattern = goal
    out = Parameters()
    for outcome in fit.classes:
        out.intercepts[GoalFormula(name, outcome, pattern)] = fit.intercepts[outcome] - fit.intercepts[NO_FAILURE]
    for (outcome, j), value in fit.slopes.items():
        if outcome == NO_FAILURE:
            continue
        theta = value - fit.slopes.get((NO_FAILURE, j), 0.0)
        if theta != 0.0:
            parameter, what = j
            if isinstance(what, TasklessFormula):
                out.slopes[TaskFormula(name, outcome, pattern, parameter, what)] = theta
            else:
                out.slopes[SingleFormula(name, outcome, pattern, parameter, what)] = theta
    out.variances = {(goal, g): v for g, v in fit.variances.items()}
    return out


def fit(
    examples: Mapping[Example, int], bins: Bins, previous: Parameters | None = None, stale: set[Goal] | None = None
) -> Parameters:
    """Return the parameters of every goal; goals not in ``stale`` keep ``previous``'s (None: refit all)."""
    by_goal: dict[Goal, dict[Example, int]] = defaultdict(dict)
    for example, n in examples.items():
        by_goal[goal_of(example)][example] = n
    previous = previous or Parameters()
    known = previous.goals()
    refit = set(by_goal) if stale is None else (stale & set(by_goal)) | (set(by_goal) - known)
    out = previous.without(refit | (known - set(by_goal)))
    for goal in sorted(refit):
        found = relative(goal, fit_goal(by_goal[goal], bins))
        out.slopes.update(found.slopes)
        out.intercepts.update(found.intercepts)
        out.variances.update(found.variances)
    return out


def goals_with_keys(examples: Mapping[Example, int], keys: set[str]) -> set[Goal]:
    """Return the goals some task of which has a property with one of ``keys`` (whose bins changed)."""
    return {
        goal_of(e)
        for e in examples
        if any(key in keys for props in task_properties(e.features).values() for key, _ in props)
    }


def formulas(
    parameters: Parameters, pair_counts: Mapping[TaskFormula, int], constant: float
) -> dict[BackoffFormula, float]:
    """Return every formula of the back-off task MLN with its weight (module docstring).

    That is, for each goal, each of its outcomes, and each pair (from
    ``pair_counts``, the binned counts of the task MLN), each single property
    of those pairs and the goal itself.  The side a goal has never shown (:func:`_one_sided`)
    has its goal formula; its pairs and singles are the success ones' if it is
    :data:`~memory_builder.mln_design.UNSEEN_FAILURE`, and none (weight 0, as
    the failures' bases) if it is success.
    """
    classes: dict[Goal, set[str]] = defaultdict(set)
    success: Counter = Counter()
    singles_ok: set[tuple[Goal, str, Property]] = set()
    singles: set[tuple[Goal, str, Property]] = set()
    pairs: set[tuple[Goal, str, TasklessFormula]] = set()
    for intercept in parameters.intercepts:
        if intercept.failure == UNSEEN_FAILURE:  # its pairs need the success pairs' base, to cancel it
            classes[goal_of(intercept)].add(intercept.failure)
    for learned, n in pair_counts.items():
        goal = goal_of(learned)
        classes[goal].add(learned.failure)
        pairs.add((goal, learned.parameter, learned.properties))
        props = [(goal, learned.parameter, p) for p in learned.properties if p not in PLACEHOLDERS]
        singles.update(props)
        if learned.failure == NO_FAILURE:
            success[(goal, learned.parameter, learned.properties)] += n
            singles_ok.update(props)
    out: dict[BackoffFormula, float] = {}
    for goal, parameter, pair in pairs:
        n = success.get((goal, parameter, pair), 0)
        base = constant + math.log(n) if n else 0.0
        for outcome in classes[goal]:
            f = TaskFormula(goal[0], outcome, goal[1], parameter, pair)
            out[f] = base + parameters.slopes.get(f, 0.0)
    for goal, parameter, prop in singles:
        base = constant if (goal, parameter, prop) in singles_ok else 0.0
        for outcome in classes[goal]:
            s = SingleFormula(goal[0], outcome, goal[1], parameter, prop)
            out[s] = base + parameters.slopes.get(s, 0.0)
    for g, b in parameters.intercepts.items():
        out[g] = constant + b
    return out
