"""Combining ground formulas and counting their worlds (thesis 5.1.2 - 5.1.4).

Given the ground conjunctions of one independent component (already
conjoined with the evidence), this module

1. builds the *compatibility graph* -- an edge joins two ground formulas that
   some world satisfies together (figure 5.4) -- with networkx, whose maximal
   cliques bound the combinations that can exist;
2. enumerates every *consistent combination*: every set of ground formulas
   that some world satisfies jointly (table 5.3), each exactly once, by a
   depth-first search over the graph that extends a combination only with
   later neighbours of all its members and prunes as soon as the joint
   conjunction admits no world (pairwise compatibility is not enough for
   functional blocks);
3. counts the worlds of each combination exactly (Python integers): the
   "maximum number of worlds" of table 5.3;
4. turns these into the worlds in which *exactly* that combination holds --
   the containment step of table 5.4 -- by the superset Moebius transform on
   the (downward-closed) family of combinations;
5. sums equation 5.3, ``|X_f| + sum_c a(c) exp(sum of weights)``, in log space.

Numerators for any number of queries are computed in the same pass: each
combination also carries the number of its worlds that satisfy each query.

Example (listing 5.3 with the evidence of listing 5.4, see the tests for the
whole of table 5.4)::

    >>> from pracmln_fastexact.worldspace import WorldSpace
    >>> space = WorldSpace.from_blocks([("binary", 1)] * 3, [None] * 3)
    >>> formulas = [(1.0, {0: (True, 1)}), (2.0, {0: (True, 0)})]
    >>> table = world_table(space, formulas, [0, 1, 2])
    >>> sorted((c, n) for c, n in table.items())
    [((), 0), ((0,), 4), ((1,), 4)]
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .logspace import log_sum
from .worldspace import Term, WorldSpace

if TYPE_CHECKING:  # networkx is imported on the first graph (a quarter second; most queries need none)
    import networkx as nx

#: A ground formula of a component: (weight, term); weight -inf forbids its worlds.
WeightedTerm = tuple


def compatibility_graph(space: WorldSpace, formulas: Sequence[WeightedTerm]) -> nx.Graph:
    """Nodes are formula indices; an edge means "satisfiable together".

    Two terms are satisfiable together unless they put contradicting
    constraints on a variable they share; each term alone admits worlds.  On
    a variable that only positive constraints ``(True, code)`` touch, two
    terms contradict each other when their codes differ, which sparse
    products of the terms' indicator matrices count for all pairs at once
    (shared variables minus shared constraints); on any other variable the
    groups of terms that constrain it alike are merged pairwise.
    """
    from scipy import sparse

    n = len(formulas)
    mixed = {v for _, term in formulas for v, c in term.items() if not c[0]}
    columns: dict = {}  # (variable, code) or variable -> column of the indicator matrices
    # (rows, columns) of the nonzero entries: a term's (variable, code) constraints, its variables
    same: tuple[list[int], list[int]] = ([], [])
    shared: tuple[list[int], list[int]] = ([], [])
    groups: dict[int, dict] = {}  # mixed variable -> constraint -> formulas
    dead: set[int] = set()
    for i, (_, term) in enumerate(formulas):
        for v, c in term.items():
            if space.count(v, c) == 0:
                dead.add(i)  # admits no world (WorldSpace.term makes no such term)
            if v in mixed:
                groups.setdefault(v, {}).setdefault(c, []).append(i)
                continue
            for entries, key in ((same, (v, c[1])), (shared, v)):
                entries[0].append(i)
                entries[1].append(columns.setdefault(key, len(columns)))
    conflicts = np.zeros((n, n), dtype=bool)
    if columns:
        counts = []
        for rows, cols in (same, shared):
            matrix = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, len(columns)))
            counts.append(matrix @ matrix.T)
        conflicts |= (counts[1] - counts[0]).toarray() > 0
    for v, by_constraint in groups.items():
        constraints = list(by_constraint)
        for a, first in enumerate(constraints):
            for second in constraints[a + 1 :]:
                merged = space.merge(first, second)
                if merged is None or space.count(v, merged) == 0:
                    rows, cols = np.ix_(by_constraint[first], by_constraint[second])
                    conflicts[rows, cols] = conflicts[cols.T, rows.T] = True
    conflicts[list(dead), :] = conflicts[:, list(dead)] = True
    import networkx as nx

    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from(zip(*(index.tolist() for index in np.nonzero(np.triu(~conflicts, k=1)))))
    return graph


def combination_estimate(graph: nx.Graph, cap: float = 1e12) -> float:
    """Return an upper bound on the number of combinations: sum over the maximal cliques (networkx) of 2**size."""
    import networkx as nx

    total = 1.0
    for clique in nx.find_cliques(graph):
        total += 2.0 ** min(len(clique), 60)
        if total > cap:
            return cap
    return total


def _recount(space: WorldSpace, count: int, term: Term, merged: Term, variables: Iterable[int]) -> int:
    """Count the worlds of ``merged`` given the ``count`` of ``term`` it refines on ``variables``.

    The result is exact: each variable's factor divides the product.
    """
    for v in variables:
        count = count // space.count(v, term.get(v)) * space.count(v, merged.get(v))
    return count


def consistent_combinations(
    space: WorldSpace, formulas: Sequence[WeightedTerm], variables: Sequence[int], graph: nx.Graph | None = None
) -> dict[tuple[int, ...], tuple[Term, int]]:
    """Every consistent combination with its merged term and world count.

    Returns a dict ``{formula indices (sorted tuple): (term, count)}``; the
    empty combination maps to all worlds over ``variables``.
    """
    graph = compatibility_graph(space, formulas) if graph is None else graph
    later = {i: sorted(j for j in graph[i] if j > i) for i in graph}
    table: dict[tuple[int, ...], tuple[Term, int]] = {(): ({}, space.total_worlds(variables))}
    stack: list[tuple[tuple[int, ...], Term, int, list[int]]] = [((), {}, table[()][1], sorted(graph.nodes))]
    while stack:
        combo, term, count, candidates = stack.pop()
        for pos, j in enumerate(candidates):
            extra = formulas[j][1]
            merged = space.conjoin(term, extra)
            if merged is None:
                continue
            new_count = _recount(space, count, term, merged, extra)
            if new_count == 0:
                continue
            new_combo = combo + (j,)
            table[new_combo] = (merged, new_count)
            neighbours = later[j]
            rest = [k for k in candidates[pos + 1 :] if k in graph[j]] if combo else neighbours
            if rest:
                stack.append((new_combo, merged, new_count, rest))
    return table


def exact_counts(table: dict, columns: np.ndarray) -> np.ndarray:
    """Apply the superset Moebius transform (thesis table 5.4).

    It goes from "worlds where at least combination c holds" to "worlds where
    exactly c holds".

    ``columns`` has one row per entry of ``table`` (same order) holding
    integer counts (object dtype); the transform is applied to each column.
    """
    keys = list(table)
    index = {k: i for i, k in enumerate(keys)}
    out = columns.copy()
    members: dict[int, list[int]] = {}
    for i, k in enumerate(keys):
        for e in k:
            members.setdefault(e, []).append(i)
    for e, rows in members.items():
        for i in rows:
            k = keys[i]
            out[index[tuple(x for x in k if x != e)]] -= out[i]
    return out


def world_table(space: WorldSpace, formulas: Sequence[WeightedTerm], variables: Sequence[int]) -> dict:
    """Worlds in which exactly each combination holds (table 5.4's last column)."""
    table = consistent_combinations(space, formulas, variables)
    counts = np.array([[n] for _, n in table.values()], dtype=object)
    exact = exact_counts(table, counts)
    return {k: int(exact[i, 0]) for i, k in enumerate(table)}


def count_with(space: WorldSpace, term: Term, count: int, query: Sequence[Term]) -> int:
    """Count the worlds of a combination (``term``, ``count``) that also satisfy a query.

    The query is given as pairwise disjoint terms.
    """
    total = 0
    for q in query:
        merged = space.conjoin(term, q)
        if merged is not None:
            total += _recount(space, count, term, merged, q)
    return total


def log_sums(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Sequence[int],
    queries: Sequence[Sequence[Term]],
    graph: nx.Graph | None = None,
) -> tuple[float, list[float], int]:
    """Return ln of equation 5.3's sum over the component, and of each query's numerator.

    Returns ``(log_z, [log_numerator...], number_of_combinations)``; a
    numerator of no world is ``-inf``.
    """
    table = consistent_combinations(space, formulas, variables, graph)
    rows = []
    for term, count in table.values():
        rows.append([count] + [count_with(space, term, count, q) for q in queries])
    exact = exact_counts(table, np.array(rows, dtype=object))
    logw = np.array([sum(formulas[i][0] for i in combo) for combo in table], dtype=float)
    results = []
    for col in range(exact.shape[1]):
        results.append(_logsumexp_counts(exact[:, col], logw))
    return results[0], results[1:], len(table)


def _logsumexp_counts(counts: np.ndarray, logw: np.ndarray) -> float:
    """Return ln sum_i counts[i] * exp(logw[i]) for non-negative integer counts."""
    terms = [math.log(int(n)) + w for n, w in zip(counts, logw) if n > 0 and w != -math.inf]
    return log_sum(terms)
