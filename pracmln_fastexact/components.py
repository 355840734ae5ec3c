"""Independent components and conditioning: how FastExact splits its sums.

Beyond the thesis (chapter 5 combines every ground formula with every other):

* ground formulas that share no variable (no ground atom and no functional
  block) are independent, so ``Z`` is the product of the components' sums
  and of the world counts of untouched variables; a query term's numerator
  is the product of each component's numerator for the term's constraints on
  it, so queries spanning components never merge them;
* a component too large for either summation route -- many formulas all
  sharing one atom, say ``p(?x) ^ q(C)`` over a big domain, where combinations
  and class enumeration are both exponential -- is *conditioned* on its most
  shared variable: for each class of that variable's values (values no
  formula tells apart form one class) the formulas are simplified, the rest
  splits into components again, and the class sums are added, weighted by
  the class size.  This is exact and recursive.

Each leaf component is summed by :mod:`.combination` or :mod:`.enumeration`,
whichever a quick estimate says is cheaper (``route='auto'``).

    >>> from pracmln_fastexact.worldspace import WorldSpace
    >>> space = WorldSpace.from_blocks([("binary", 1)] * 4, [None] * 4)
    >>> hub = [(1.0, {0: (True, 1), v: (True, 1)}) for v in (1, 2, 3)]
    >>> log_z, _ = solve(space, hub, [0, 1, 2, 3], [], "auto", Tally())
    >>> round(log_z, 6) == round(math.log((1 + math.e) ** 3 + 2 ** 3), 6)
    True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from . import combination, enumeration
from .combination import WeightedTerm
from .logspace import log_sum
from .worldspace import Constraint, Term, WorldSpace

if TYPE_CHECKING:  # networkx is imported on the first graph (see combination)
    import networkx as nx

#: Class enumerations cheaper than this run without estimating anything else.
CHEAP_ENUMERATION = 2e5
#: More combinations than this are not enumerated; the component is conditioned.
COMBINATION_BUDGET = 2e5
#: Components with more ground formulas than this get no compatibility graph
#: just for an estimate.
GRAPH_LIMIT = 400


@dataclass
class Tally:
    """What the solver did, for ``FastExact.stats``."""

    routes: list = field(default_factory=list)
    combinations: int = 0
    conditioned: int = 0


def split(formulas: Sequence[WeightedTerm]) -> list[tuple[list[int], list[int]]]:
    """Components of the formulas as (variables, formula indices)."""
    parent: dict[int, int] = {}

    def find(v: int) -> int:
        while parent.setdefault(v, v) != v:
            parent[v] = parent[parent[v]]
            v = parent[v]
        return v

    for _, term in formulas:
        variables = iter(term)
        root = find(next(variables))
        for v in variables:
            other = find(v)
            if other != root:
                parent[other] = root
    groups: dict[int, tuple[list, list]] = {}
    for v in parent:
        groups.setdefault(find(v), ([], []))[0].append(v)
    for i, (_, term) in enumerate(formulas):
        groups[find(next(iter(term)))][1].append(i)
    return list(groups.values())


def solve(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Sequence[int],
    queries: Sequence[Sequence[Term]],
    route: str,
    tally: Tally,
) -> tuple[float, list[float]]:
    """Return ln Z over ``variables`` and ln of each query's numerator (``-inf``: none).

    A query is a list of pairwise disjoint terms.  Its numerator is the sum
    over its terms, and a term's numerator is a product over the components:
    in each component, the numerator of the term's constraints on its
    variables; on an untouched variable, the fraction of its values the term
    allows.  So queries never join components.
    """
    comps = split(formulas)
    component_of = {v: ci for ci, (vs, _) in enumerate(comps) for v in vs}
    touched = set(component_of)
    log_z = space.log_total_worlds([v for v in variables if v not in touched])
    # each query term as (log fraction on untouched variables, [(component, sub-term index)])
    sub_terms: list[dict] = [{} for _ in comps]
    plans = []
    for query in queries:
        plan = []
        for term in query:
            untouched = 0.0
            parts: dict[int, Term] = {}
            for v, c in term.items():
                ci = component_of.get(v)
                if ci is None:
                    n = space.count(v, c)
                    untouched = -math.inf if n == 0 else untouched + math.log(n / len(space.allowed[v]))
                else:
                    parts.setdefault(ci, {})[v] = c
            refs = []
            for ci, part in parts.items():
                key = frozenset(part.items())
                refs.append((ci, sub_terms[ci].setdefault(key, (len(sub_terms[ci]), part))[0]))
            plan.append((untouched, refs))
        plans.append(plan)
    shares = []  # per component: (ln Z_c, [ln numerator of each sub-term])
    for ci, (vs, fis) in enumerate(comps):
        comp_queries = [[part] for _, part in sub_terms[ci].values()]
        comp_z, comp_nums = _solve_component(space, [formulas[i] for i in fis], sorted(vs), comp_queries, route, tally)
        log_z += comp_z
        shares.append((comp_z, comp_nums))
    if log_z == -math.inf:
        return log_z, [-math.inf] * len(queries)
    nums = []
    for plan in plans:
        values = []
        for untouched, refs in plan:
            value = log_z + untouched
            for ci, k in refs:
                comp_z, comp_nums = shares[ci]
                value += comp_nums[k] - comp_z
            values.append(value)
        nums.append(log_sum(values))
    return log_z, nums


def _solve_component(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Sequence[int],
    queries: Sequence[Sequence[Term]],
    route: str,
    tally: Tally,
) -> tuple[float, list[float]]:
    enum_cost = enumeration.class_enumeration_cost(space, formulas, variables, queries)
    states = enum_cost / (len(formulas) + len(queries) + 1)
    if (
        route != "combinations"
        and states <= enumeration.MAX_STATES
        and (route == "enumeration" or enum_cost <= CHEAP_ENUMERATION)
    ):
        return _leaf(space, formulas, variables, queries, "enumeration", tally)
    if route != "enumeration" and (route == "combinations" or len(formulas) <= GRAPH_LIMIT):
        graph = combination.compatibility_graph(space, formulas)
        combos = combination.combination_estimate(graph, cap=1e13)
        if combos <= COMBINATION_BUDGET:
            if route == "auto" and states <= enumeration.MAX_STATES and enum_cost < combos * (len(queries) + 1):
                return _leaf(space, formulas, variables, queries, "enumeration", tally)
            return _leaf(space, formulas, variables, queries, "combinations", tally, graph)
    if route == "auto" and states <= enumeration.MAX_STATES:
        return _leaf(space, formulas, variables, queries, "enumeration", tally)
    return _condition(space, formulas, variables, queries, route, tally)


def _leaf(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Sequence[int],
    queries: Sequence[Sequence[Term]],
    used: str,
    tally: Tally,
    graph: nx.Graph | None = None,
) -> tuple[float, list[float]]:
    tally.routes.append(used)
    if used == "enumeration":
        log_z, nums, _ = enumeration.log_sums_by_classes(space, formulas, variables, queries)
    else:
        log_z, nums, size = combination.log_sums(space, formulas, variables, queries, graph)
        tally.combinations += size
    return log_z, nums


def _satisfies(code: int, c: Constraint) -> bool:
    return code == c[1] if c[0] else code not in c[1]


def _condition(
    space: WorldSpace,
    formulas: Sequence[WeightedTerm],
    variables: Sequence[int],
    queries: Sequence[Sequence[Term]],
    route: str,
    tally: Tally,
) -> tuple[float, list[float]]:
    """Sum over the value classes of the most shared variable (see module doc)."""
    tally.conditioned += 1
    uses: dict[int, int] = {}
    for _, term in formulas:
        for v in term:
            uses[v] = uses.get(v, 0) + 1
    hub = max(uses, key=lambda v: (uses[v], -len(space.allowed[v]), -v))
    ((reps, sizes),) = enumeration.value_classes(space, formulas, [hub], queries)
    rest = [v for v in variables if v != hub]
    class_nums: list[list[float]]  # per query: its numerator in each value class
    class_z, class_nums = [], [[] for _ in queries]
    for code, size in zip(reps, sizes):
        offset, sub = math.log(size), []
        for weight, term in formulas:
            if hub not in term:
                sub.append((weight, term))
            elif _satisfies(code, term[hub]):
                reduced = {v: c for v, c in term.items() if v != hub}
                if reduced:
                    sub.append((weight, reduced))
                else:
                    offset += weight
        if offset == -math.inf:
            continue  # a forbidden conjunction holds in every world of this class
        sub_queries = [
            [{v: c for v, c in t.items() if v != hub} for t in q if hub not in t or _satisfies(code, t[hub])]
            for q in queries
        ]
        log_z, nums = solve(space, sub, rest, sub_queries, route, tally)
        class_z.append(offset + log_z)
        for i, num in enumerate(nums):
            class_nums[i].append(offset + num)
    return log_sum(class_z), [log_sum(n) for n in class_nums]
