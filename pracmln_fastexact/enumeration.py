"""Exact enumeration in log space: FastExact's second route and its fallback.

Two enumerations live here:

* :func:`log_sums_by_classes` -- for a component of conjunctive ground
  formulas.  Values of a variable that no formula or query mentions are
  interchangeable, so each variable's values are grouped into *classes* (each
  mentioned value alone, all others together with their multiplicity) and
  only the product of classes is enumerated, vectorised with numpy.  It is
  exact, and much cheaper than combining formulas when many formulas overlap
  (the thesis measured its algorithm 46x slower than plain enumeration on
  pracmln's taxonomies example; see ``FastExact``'s route choice).
* :func:`log_enumeration_ask` -- pracmln's EnumerationAsk in log space, for
  MLNs FastExact cannot count (formulas that are not conjunctions, degrees
  of truth outside a fuzzy conjunction); enabled with ``fallback=True``.
  Unlike EnumerationAsk it does not overflow once a world's weight sum
  passes ~709.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.special import logsumexp

from .logspace import log_sum
from .worldspace import Term, WorldSpace

if TYPE_CHECKING:
    from .combination import WeightedTerm

#: a pracmln ``Inference`` over a grounded MRF (pracmln has no type stubs)
Inference = Any
#: per variable: (representative codes, multiplicities), as :func:`value_classes` returns them
ValueClasses = list[tuple[list[int], list[int]]]

#: Above this many class combinations the class enumeration is not attempted.
MAX_STATES = 4_000_000


def _mentioned(space: WorldSpace, terms: Iterable[Term], v: int) -> set:
    codes: set[int] = set()
    for term in terms:
        c = term.get(v)
        if c is not None:
            codes.update((c[1],) if c[0] else c[1])
    return codes & space.allowed[v]


def value_classes(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Iterable[int],
    queries: Sequence[Sequence[Term]],
) -> ValueClasses:
    """Per variable: (representative codes, multiplicities)."""
    terms = [t for _, t in formulas] + [t for q in queries for t in q]
    classes = []
    for v in variables:
        mentioned = sorted(_mentioned(space, terms, v))
        reps, sizes = list(mentioned), [1] * len(mentioned)
        rest = sorted(space.allowed[v] - set(mentioned))
        if rest:
            reps.append(rest[0])
            sizes.append(len(rest))
        classes.append((reps, sizes))
    return classes


def class_enumeration_cost(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Iterable[int],
    queries: Sequence[Sequence[Term]],
) -> float:
    """Return the number of class combinations times the formulas and queries to test."""
    states = 1.0
    for reps, _ in value_classes(space, formulas, variables, queries):
        states *= len(reps)
    return states * (len(formulas) + len(queries) + 1)


def _satisfied(space: WorldSpace, term: Term, axes: dict, reps: ValueClasses) -> np.ndarray:
    """Boolean array over the class grid: where ``term`` holds."""
    shape = [len(r) for r, _ in reps]
    mask = np.ones([1] * len(shape), dtype=bool)
    for v, c in term.items():
        axis = axes[v]
        codes = reps[axis][0]
        ok = np.array([(code == c[1]) if c[0] else (code not in c[1]) for code in codes])
        view = [1] * len(shape)
        view[axis] = len(codes)
        mask = mask & ok.reshape(view)
    return np.broadcast_to(mask, shape)


def _add_cells(
    formulas: Iterable[WeightedTerm], axes: dict, reps: ValueClasses, logw: np.ndarray, forbidden: np.ndarray
) -> list:
    """Add the formulas that only fix values to ``logw`` / ``forbidden`` in place and return the others.

    Those are the formulas whose constraints all fix a value (``(True, code)``).
    Such a term holds on one class per variable it mentions, i.e. on one
    cell of the grid of those variables: the formulas are grouped by the
    variables they mention and their weights added into each group's small
    grid at once (``numpy.add.at``), which is then broadcast over the rest.
    """
    position = [{code: i for i, code in enumerate(r)} for r, _ in reps]
    groups: dict[tuple, tuple[list, list, list]] = {}
    rest = []
    for weight, term in formulas:
        if not all(c[0] for c in term.values()):
            rest.append((weight, term))
            continue
        key = tuple(sorted(axes[v] for v in term))
        cells, weights, forbids = groups.setdefault(key, ([], [], []))
        cell = tuple(position[axes[v]].get(c[1]) for v, c in sorted(term.items(), key=lambda vc: axes[vc[0]]))
        if None in cell:
            continue  # a value the evidence rules out: the term never holds
        (forbids if weight == -math.inf else cells).append(cell)
        if weight != -math.inf:
            weights.append(weight)
    for key, (cells, weights, forbids) in groups.items():
        view = [1] * logw.ndim
        for axis in key:
            view[axis] = logw.shape[axis]
        small = tuple(logw.shape[axis] for axis in key)
        if cells:
            grid = np.zeros(small)
            np.add.at(grid, tuple(np.array(cells).T), weights)
            logw += grid.reshape(view)
        if forbids:
            grid = np.zeros(small, dtype=bool)
            grid[tuple(np.array(forbids).T)] = True
            forbidden |= grid.reshape(view)
    return rest


def log_sums_by_classes(
    space: WorldSpace, formulas: Sequence[WeightedTerm], variables: Sequence[int], queries: Sequence[Sequence[Term]]
) -> tuple[float, list[float], int]:
    """Compute what :func:`pracmln_fastexact.combination.log_sums` does (same contract) on a grid of value classes."""
    variables = list(variables)
    reps = value_classes(space, formulas, variables, queries)
    shape = [len(r) for r, _ in reps]
    axes = {v: i for i, v in enumerate(variables)}
    logw = np.zeros(shape)
    forbidden = np.zeros(shape, dtype=bool)
    for weight, term in _add_cells(formulas, axes, reps, logw, forbidden):
        sat = _satisfied(space, term, axes, reps)
        if weight == -math.inf:
            forbidden |= sat
        else:
            logw = logw + weight * sat
    logmult = np.zeros(shape)
    for i, (_, sizes) in enumerate(reps):
        view = [1] * len(shape)
        view[i] = len(sizes)
        logmult = logmult + np.log(np.array(sizes, dtype=float)).reshape(view)
    total = np.where(forbidden, -np.inf, logw + logmult)
    log_z = log_sum(total)
    position = [{code: i for i, code in enumerate(r)} for r, _ in reps]
    marginals: dict[int, np.ndarray] = {}
    numerators = []
    for query in queries:
        single = _single_value(query)
        if single is not None:  # one variable takes one value: a slice of its marginal
            v, code = single
            axis = axes[v]
            if axis not in marginals:
                others = tuple(a for a in range(len(shape)) if a != axis)
                marginals[axis] = logsumexp(total, axis=others) if others else total
            index = position[axis].get(code)  # None: a value the evidence rules out
            numerators.append(-math.inf if index is None else float(marginals[axis][index]))
            continue
        mask = np.zeros(shape, dtype=bool)
        for term in query:
            mask |= _satisfied(space, term, axes, reps)
        numerators.append(log_sum(np.where(mask, total, -np.inf)))
    return log_z, numerators, int(np.prod(shape))


def _single_value(query: Sequence[Term]) -> tuple[int, int] | None:
    """Return ``(variable, code)`` when the query is the one term "this variable has this value", else None.

    Such a query is a query atom of a functional block, or a binary atom.
    """
    if len(query) != 1 or len(query[0]) != 1:
        return None
    ((v, (fixed, code)),) = query[0].items()
    return (v, code) if fixed else None


def log_enumeration_ask(inference: Inference) -> tuple[dict, float, int]:
    """EnumerationAsk over every world of a pracmln inference, in log space.

    Returns ``(results, log_z, worlds)`` with ``results`` keyed like
    EnumerationAsk's.  Soft evidence (FirstOrderLogic with degrees of truth)
    is not supported -- exactly as in EnumerationAsk's hard-evidence path,
    fuzzy truth values of FuzzyLogic count with their degree.
    """
    from pracmln.mln.constants import HARD
    from pracmln.mln.errors import SatisfiabilityException
    from pracmln.mln.grounding.fastconj import FastConjunctionGrounding

    mrf = inference.mrf
    grounder = FastConjunctionGrounding(
        mrf, simplify=False, unsatfailure=False, formulas=mrf.formulas, cache=None, verbose=False, multicore=False
    )
    gfs = list(grounder.itergroundings())
    queries = inference.queries
    log_world: list[float] = []
    log_query: list[list[float]] = [[] for _ in queries]
    worlds = 0
    for world in mrf.worlds():
        worlds += 1
        total = 0.0
        for gf in gfs:
            truth = gf(world)
            if gf.weight == HARD:
                if truth != 1:
                    total = -math.inf
                    break
            elif truth:
                total += truth * gf.weight
        if total == -math.inf:
            continue
        log_world.append(total)
        for i, q in enumerate(queries):
            if q(world):
                log_query[i].append(total)
    if not log_world:
        raise SatisfiabilityException("MLN is unsatisfiable: no world satisfies the evidence and the hard formulas")
    log_z = log_sum(log_world)
    results = {}
    for q, values in zip(queries, log_query):
        results[str(q)] = math.exp(log_sum(values) - log_z) if values else 0.0
    return results, log_z, worlds
