"""FastExact: exact inference for conjunctive MLNs (thesis chapter 5) in pracmln.

``P(Q | E) = Z(Q ^ E) / Z(E)`` (equation 2.5), where each Z is computed
without enumerating worlds:

1. Evidence and hard formulas become one hard condition (section 5.1): hard
   ground conjunctions restrict the values the evidence allows; any other
   hard ground formula ``h`` contributes the pairwise disjoint DNF terms of
   ``not h`` as *forbidden* conjunctions (weight -inf), so that no world is
   counted twice.
2. Soft formulas are grounded by the improved conjunction grounder
   (:mod:`.grounding`, section 5.1.1) and conjoined with the evidence;
   contradictions are dropped, groundings the evidence makes true only add a
   constant.
3. Beyond the thesis, ground formulas that share no variable (no ground atom
   and no functional block) are independent: the problem factors into
   components, ``Z = prod_c Z_c * (worlds of untouched variables)``, and a
   query only needs its own component.
4. Each component is summed either by combining formulas (section 5.1.2-5.1.4,
   :mod:`.combination`) or by enumerating value classes
   (:mod:`.enumeration`), whichever a quick estimate says is cheaper
   (``route='auto'``); ``route='combinations'`` or ``'enumeration'`` forces one.
   The route taken is reported in :attr:`FastExact.stats`.
5. All sums are in log space with exact integer world counts, so weights of
   700 and more and domains of 10^9+ worlds neither overflow nor lose worlds.

MLNs that are not conjunctive (or have fuzzy evidence) raise
:class:`NotConjunctiveError` naming the formula, or, with ``fallback=True``,
are answered by a log-space enumeration of all worlds.

Example::

    >>> import pracmln_fastexact                      # registers FastExact
    >>> from pracmln import MLNQuery                   # doctest: +SKIP
    >>> MLNQuery(mln=mln, db=db, method='FastExact', queries='Likes').run().results  # doctest: +SKIP
"""
from __future__ import annotations

import logging
import math
from typing import Optional

from pracmln.logic.common import Logic
from pracmln.mln.constants import ALL, HARD
from pracmln.mln.errors import SatisfiabilityException
from pracmln.mln.inference.infer import Inference

from . import combination, enumeration
from .grounding import ConjunctionGrounder, NotConjunctiveError
from .worldspace import Term, UnsupportedEvidence, WorldSpace

logger = logging.getLogger(__name__)

ROUTES = ("auto", "combinations", "enumeration")
#: Below this estimated cost the class enumeration runs without looking further.
CHEAP_ENUMERATION = 2e5


class FastExact(Inference):
    """Exact inference for MLNs whose formulas are conjunctions of literals.

    Parameters (besides pracmln's ``cw``, ``cw_preds``, ``verbose``):
    ``route`` -- ``'auto'`` (default), ``'combinations'`` or ``'enumeration'``;
    ``fallback`` -- answer non-conjunctive MLNs by log-space enumeration
    instead of raising :class:`NotConjunctiveError` (default False).
    """

    def __init__(self, mrf, queries=ALL, **params):
        Inference.__init__(self, mrf, queries, **params)
        route = self._params.get("route", "auto")
        if route not in ROUTES:
            raise ValueError(f"unknown FastExact route {route!r}; choose one of {ROUTES}")
        self.route = route
        self.stats: dict = {}

    @property
    def fallback(self) -> bool:
        return bool(self._params.get("fallback", False))

    def _run(self) -> dict:
        try:
            problem = GroundProblem(self.mrf, self.queries)
        except (NotConjunctiveError, UnsupportedEvidence):
            if not self.fallback:
                raise
            results, log_z, worlds = enumeration.log_enumeration_ask(self)
            self.stats = {"route": "enumeration", "fallback": True, "components": 1,
                          "ground_formulas": 0, "combinations": 0, "worlds": worlds,
                          "log_partition": log_z}
            self._report()
            return results
        results = problem.solve(self.route)
        self.stats = problem.stats
        self._report()
        return results

    def _report(self) -> None:
        message = (f"FastExact: route {self.stats['route']}, {self.stats['components']} "
                   f"component(s), {self.stats['ground_formulas']} ground formula(s), "
                   f"{self.stats['combinations']} combination(s)")
        logger.info(message)
        if self.verbose:
            print(message)


class GroundProblem:
    """One query job: the world space, ground formulas, queries, components."""

    def __init__(self, mrf, queries):
        self.mrf = mrf
        self.space = WorldSpace.from_mrf(mrf)
        self.log_offset = 0.0
        #: soft ground formulas the evidence does not make false (incl. decided true)
        self.compatible_groundings = 0
        forbidden = self._apply_hard_formulas()
        self.formulas: list[tuple[float, Term]] = self._ground_soft_formulas()
        for term in forbidden:
            term = self.space.simplify(term)
            if term == {}:
                raise SatisfiabilityException("MLN is unsatisfiable: a hard formula is "
                                              "violated by every world the evidence allows")
            if term is not None:
                self.formulas.append((-math.inf, term))
        self.queries = [(str(q), self._query_terms(q)) for q in queries]

    # -- step 1: evidence and hard formulas ------------------------------------------

    def _apply_hard_formulas(self) -> list[Term]:
        logic, space = self.mrf.mln.logic, self.space
        restrictions, forbidden = [], []
        for formula in self.mrf.formulas:
            if formula.weight != HARD:
                continue
            for gf in formula.itergroundings(self.mrf, simplify=True):
                if isinstance(gf, Logic.TrueFalse):
                    if gf.truth() != 1:
                        raise SatisfiabilityException(
                            f"MLN is unsatisfiable: hard formula {formula} is false given the evidence")
                    continue
                literals = _conjunction_literals(gf)
                if literals is not None:
                    term = space.term(literals)
                    if term is None:
                        raise SatisfiabilityException(
                            f"MLN is unsatisfiable: hard formula {formula} contradicts the evidence")
                    restrictions.append(term)
                else:
                    negated = logic.negate(gf)
                    forbidden.extend(t for t in (space.term(d) for d in _dnf(negated))
                                     if t is not None)
        for term in restrictions:
            try:
                space.restrict(term)
            except ValueError as exc:
                raise SatisfiabilityException(f"MLN is unsatisfiable: {exc}") from exc
        return space.disjoint_terms(forbidden)

    # -- step 2: soft formulas --------------------------------------------------------

    def _ground_soft_formulas(self) -> list[tuple[float, Term]]:
        grounder = ConjunctionGrounder(self.mrf, self.space)
        out = []
        for formula in self.mrf.formulas:
            weight = formula.weight
            if weight == HARD:
                continue
            weight = float(weight)
            if weight == 0:
                grounder.structure(formula)  # still reject non-conjunctive formulas
                continue
            for literals in grounder.groundings(formula):
                term = self.space.term(literals)
                if term is None:
                    continue
                self.compatible_groundings += 1
                if term:
                    out.append((weight, term))
                else:
                    self.log_offset += weight
        return out

    def _query_terms(self, query) -> list[Term]:
        terms = [self.space.term(d) for d in _dnf(query)]
        return self.space.disjoint_terms([t for t in terms if t is not None])

    # -- step 3: components -------------------------------------------------------------

    def _components(self):
        parent: dict[int, int] = {}

        def find(v):
            while parent.setdefault(v, v) != v:
                parent[v] = parent[parent[v]]
                v = parent[v]
            return v

        def link(variables):
            variables = list(variables)
            for v in variables:
                find(v)
            for v in variables[1:]:
                parent[find(v)] = find(variables[0])

        for _, term in self.formulas:
            link(term)
        for _, terms in self.queries:
            link({v for t in terms for v in t})
        groups: dict[int, dict] = {}
        for v in list(parent):
            groups.setdefault(find(v), {"variables": [], "formulas": [], "queries": []})
            groups[find(v)]["variables"].append(v)
        for weight, term in self.formulas:
            groups[find(next(iter(term)))]["formulas"].append((weight, term))
        return groups, find

    # -- step 4: sums -------------------------------------------------------------------------

    def solve(self, route: str) -> dict:
        groups, find = self._components()
        results: dict[str, float] = {}
        for qi, (name, terms) in enumerate(self.queries):
            variables = {v for t in terms for v in t}
            if not variables:
                results[name] = 1.0 if {} in terms else 0.0
            else:
                groups[find(next(iter(variables)))]["queries"].append(qi)
        routes, combos = [], 0
        log_z = self.log_offset
        touched = set()
        for group in groups.values():
            variables = sorted(group["variables"])
            touched.update(variables)
            query_terms = [self.queries[qi][1] for qi in group["queries"]]
            if not group["formulas"]:
                log_c = self.space.log_total_worlds(variables)
                nums = [_log_count(self.space, variables, q) for q in query_terms]
                used, size = "combinations", 1
            else:
                used, (log_c, nums, size) = self._sum_component(
                    route, group["formulas"], variables, query_terms)
                routes.append(used)
                combos += size if used == "combinations" else 0
            log_z += log_c
            for qi, log_num in zip(group["queries"], nums):
                results[self.queries[qi][0]] = (
                    0.0 if log_num == -math.inf else min(1.0, math.exp(log_num - log_c)))
            if log_c == -math.inf:
                raise SatisfiabilityException("MLN is unsatisfiable: no world satisfies the "
                                              "evidence and the hard formulas")
        rest = [v for v in range(len(self.space.kinds)) if v not in touched]
        log_z += self.space.log_total_worlds(rest)
        log_z = float(log_z)
        kinds = set(routes) or {"combinations"}
        self.stats = {
            "route": kinds.pop() if len(kinds) == 1 else "mixed",
            "fallback": False,
            "components": len(routes),
            "ground_formulas": len(self.formulas),
            "compatible_groundings": self.compatible_groundings,
            "combinations": combos,
            "log_partition": log_z,
        }
        return {name: results[name] for name, _ in self.queries}

    def _sum_component(self, route, formulas, variables, queries):
        space = self.space
        enum_cost: Optional[float] = None
        if route in ("auto", "enumeration"):
            enum_cost = enumeration.class_enumeration_cost(space, formulas, variables, queries)
        if route == "enumeration" or (route == "auto" and enum_cost <= CHEAP_ENUMERATION):
            return "enumeration", enumeration.log_sums_by_classes(space, formulas, variables, queries)
        graph = combination.compatibility_graph(space, formulas)
        if route == "auto":
            states = enum_cost / (len(formulas) + len(queries) + 1)
            combo_cost = combination.combination_estimate(graph) * (len(queries) + 1)
            if states <= enumeration.MAX_STATES and enum_cost < combo_cost:
                return "enumeration", enumeration.log_sums_by_classes(
                    space, formulas, variables, queries)
        return "combinations", combination.log_sums(space, formulas, variables, queries, graph)


def _log_count(space: WorldSpace, variables, terms) -> float:
    n = sum(space.count_term(t, variables) for t in terms)
    return math.log(n) if n else -math.inf


def _conjunction_literals(gf) -> Optional[list[tuple[int, bool]]]:
    """The literals of a ground conjunction (or single literal), else None."""
    children = gf.children if isinstance(gf, Logic.Conjunction) else [gf]
    out = []
    for c in children:
        if isinstance(c, Logic.GroundLit):
            out.append((c.gndatom.idx, not c.negated))
        elif isinstance(c, Logic.GroundAtom):
            out.append((c.idx, True))
        elif isinstance(c, Logic.TrueFalse) and c.truth() == 1:
            continue
        else:
            return None
    return out


def _dnf(gf) -> list[list[tuple[int, bool]]]:
    """Disjunctive normal form of a ground formula as lists of literals."""
    if isinstance(gf, Logic.GroundLit):
        return [[(gf.gndatom.idx, not gf.negated)]]
    if isinstance(gf, Logic.GroundAtom):
        return [[(gf.idx, True)]]
    if isinstance(gf, Logic.TrueFalse):
        truth = gf.truth()
        if truth not in (0, 1):
            raise NotConjunctiveError(gf, "fuzzy truth constant")
        return [[]] if truth == 1 else []
    if isinstance(gf, Logic.Conjunction):
        out = [[]]
        for child in gf.children:
            out = [a + b for a in out for b in _dnf(child)]
        return out
    if isinstance(gf, Logic.Disjunction):
        return [t for child in gf.children for t in _dnf(child)]
    if isinstance(gf, (Logic.Negation, Logic.Implication, Logic.Biimplication)):
        nnf = gf.nnf()
        if type(nnf) is type(gf) and isinstance(gf, Logic.Negation):
            child = gf.children[0]
            if isinstance(child, Logic.GroundLit):
                return [[(child.gndatom.idx, child.negated)]]
            if isinstance(child, Logic.GroundAtom):
                return [[(child.idx, False)]]
            raise NotConjunctiveError(gf, "cannot push negation inwards")
        return _dnf(nnf)
    raise NotConjunctiveError(gf, f"unsupported ground formula type {type(gf).__name__}")
