"""FastExact: exact inference for conjunctive MLNs (thesis chapter 5) in pracmln.

``P(Q | E) = Z(Q ^ E) / Z(E)`` (equation 2.5), where each Z is computed
without enumerating worlds:

1. Evidence and hard formulas become one hard condition (section 5.1): hard
   ground conjunctions restrict the values the evidence allows; any other
   hard ground formula ``h`` contributes the pairwise disjoint DNF terms of
   ``not h`` as *forbidden* conjunctions (weight -inf: a world in which any
   of them holds has weight 0, however many hold).  Beyond the thesis, a
   hard definition ``a <=> phi`` of an atom that occurs nowhere else is
   eliminated instead, and queries on ``a`` ask for ``phi``
   (:mod:`.definitions`).
2. Soft formulas are grounded by the improved conjunction grounder
   (:mod:`.grounding`, section 5.1.1) and conjoined with the evidence;
   contradictions are dropped, groundings the evidence makes true only add a
   constant.
3. Beyond the thesis, ground formulas that share no variable (no ground atom
   and no functional block) are independent: the problem factors into
   components, ``Z = prod_c Z_c * (worlds of untouched variables)``, and a
   query's numerator is a product over the components, too (a query never
   joins them); a component too large to sum is conditioned on its most
   shared variable (:mod:`.components`).
4. Each component is summed either by combining formulas (section 5.1.2-5.1.4,
   :mod:`.combination`) or by enumerating value classes
   (:mod:`.enumeration`), whichever a quick estimate says is cheaper
   (``route='auto'``); ``route='combinations'`` or ``'enumeration'`` forces one.
   The route taken is reported in :attr:`FastExact.stats`.
5. All sums are in log space with exact integer world counts, so weights of
   700 and more and domains of 10^9+ worlds neither overflow nor lose worlds.

Under pracmln's ``FuzzyLogic``, atoms of fuzzy predicates that the evidence
gives a degree of truth are counted too, beyond the thesis: a conjunction is
the minimum of its literals there, so a ground conjunction is the least degree
of its fuzzy literals times whether its other literals hold, a term of that
weight over those.

MLNs that are not conjunctive raise :class:`NotConjunctiveError` naming the
formula, and evidence FastExact cannot count (a degree of truth elsewhere)
:class:`~pracmln_fastexact.worldspace.UnsupportedEvidence`.  With ``fallback=True``, beyond
the thesis, a non-conjunctive soft formula is grounded by pracmln and each
ground formula split into pairwise disjoint DNF conjunctions of the same
weight (exact, as at most one of them holds in a world; ``stats['fallback']``
and ``stats['split_formulas']`` say so); what still cannot be counted
(fuzzy truth values, soft evidence) is answered by a log-space enumeration of
all worlds.

Example::

    >>> import pracmln_fastexact                      # registers FastExact
    >>> from pracmln import MLNQuery                   # doctest: +SKIP
    >>> MLNQuery(mln=mln, db=db, method='FastExact', queries='Likes').run().results  # doctest: +SKIP
"""

from __future__ import annotations

import contextlib
import gc
import logging
import math
from collections.abc import Iterable, Iterator
from typing import Any

from pracmln.logic.common import Logic
from pracmln.mln.constants import ALL, HARD
from pracmln.mln.errors import SatisfiabilityException
from pracmln.mln.inference.infer import Inference

from . import components, definitions, enumeration
from .grounding import ConjunctionGrounder, NotConjunctiveError
from .worldspace import Term, UnsupportedEvidence, WorldSpace

logger = logging.getLogger(__name__)

ROUTES = ("auto", "combinations", "enumeration")

#: pracmln objects (pracmln has no type stubs): a grounded MRF; a formula or ground formula
MRF = Any
Formula = Any


class FastExact(Inference):
    """Exact inference for MLNs whose formulas are conjunctions of literals.

    Parameters (besides pracmln's ``cw``, ``cw_preds``, ``verbose``):
    ``route`` -- ``'auto'`` (default), ``'combinations'`` or ``'enumeration'``;
    ``fallback`` -- answer non-conjunctive MLNs (disjoint DNF of the soft
    formulas, else log-space enumeration) instead of raising
    :class:`NotConjunctiveError` (default False).
    """

    def __init__(self, mrf: MRF, queries: str | Formula | list[str | Formula] = ALL, **params: Any) -> None:
        Inference.__init__(self, mrf, queries, **params)
        route = self._params.get("route", "auto")
        if route not in ROUTES:
            raise ValueError(f"unknown FastExact route {route!r}; choose one of {ROUTES}")
        self.route = route
        self.stats: dict = {}

    @property
    def fallback(self) -> bool:
        """Whether non-conjunctive MLNs are answered instead of refused (the ``fallback`` parameter)."""
        return bool(self._params.get("fallback", False))

    def _run(self) -> dict:
        with collector_paused():
            return self._answer()

    def _answer(self) -> dict:
        try:
            problem = GroundProblem(self.mrf, self.queries, split_soft=self.fallback)
        except (NotConjunctiveError, UnsupportedEvidence):
            if not self.fallback:
                raise
            results, log_z, worlds = enumeration.log_enumeration_ask(self)
            self.stats = {
                "route": "enumeration",
                "fallback": True,
                "split_formulas": 0,
                "components": 1,
                "ground_formulas": 0,
                "combinations": 0,
                "worlds": worlds,
                "log_partition": log_z,
            }
            self._report()
            return results
        results = problem.solve(self.route)
        self.stats = problem.stats
        self._report()
        return results

    def _report(self) -> None:
        message = (
            f"FastExact: route {self.stats['route']}, {self.stats['components']} "
            f"component(s), {self.stats['ground_formulas']} ground formula(s), "
            f"{self.stats['combinations']} combination(s)"
        )
        logger.info(message)
        if self.verbose:
            print(message)


class GroundProblem:
    """One query job: the world space, ground formulas, queries, components."""

    def __init__(self, mrf: MRF, queries: Iterable[Formula], split_soft: bool = False) -> None:
        self.mrf = mrf
        self.space = WorldSpace.from_mrf(mrf)
        self.log_offset = 0.0
        #: split non-conjunctive soft formulas into disjoint DNF terms (else: refuse them)
        self.split_soft = split_soft
        self.split_formulas = 0
        #: soft ground formulas the evidence does not make false (incl. decided true)
        self.compatible_groundings = 0
        #: eliminated hard definitions a <=> phi, as {atom index: phi} (:mod:`.definitions`)
        self.definitions: dict = {}
        if self.space.degrees and any(f.weight == HARD for f in mrf.formulas):
            raise UnsupportedEvidence("hard formulas beside degrees of truth cannot be counted; use fallback=True")
        hard = self._apply_hard_formulas()
        self.formulas: list[tuple[float, Term]] = self._ground_soft_formulas()
        used = {v for _, term in self.formulas for v in term}
        found = definitions.find(hard, self.space, used)
        self.definitions = {atom: phi for atom, (_, phi) in found.items()}
        eliminated = {id(gf) for gf, _ in found.values()}
        for gf, _ in hard:
            if id(gf) in eliminated:
                continue
            for term in self._disjoint_terms(self.mrf.mln.logic.negate(gf)):
                if term == {}:
                    raise SatisfiabilityException(
                        "MLN is unsatisfiable: a hard formula is violated by every world the evidence allows"
                    )
                self.formulas.append((-math.inf, term))
        self.queries = [(str(q), self._disjoint_terms(q)) for q in queries]

    # -- step 1: evidence and hard formulas ------------------------------------------

    def _apply_hard_formulas(self) -> list:
        """Restrict the world space by the hard conjunctions; return the other hard ground formulas.

        Each of those forbids the worlds of its negation, and comes with its
        split into a definition ``a <=> phi`` if it is one.
        """
        space, evidence = self.space, self.mrf.evidence
        restrictions, others = [], []
        for formula in self.mrf.formulas:
            if formula.weight != HARD:
                continue
            biimplication = isinstance(formula, Logic.Biimplication)
            for gf in formula.itergroundings(self.mrf, simplify=not biimplication):
                split = None
                if biimplication:  # recognise a definition before pracmln rewrites it
                    split = definitions.split_definition(gf, evidence)
                    gf = gf.simplify(evidence)
                if isinstance(gf, Logic.TrueFalse):
                    if gf.truth() != 1:
                        raise SatisfiabilityException(
                            f"MLN is unsatisfiable: hard formula {formula} is false given the evidence"
                        )
                    continue
                literals = _conjunction_literals(gf)
                if literals is None:
                    others.append((gf, split))
                    continue
                term = space.term(literals)
                if term is None:
                    raise SatisfiabilityException(
                        f"MLN is unsatisfiable: hard formula {formula} contradicts the evidence"
                    )
                restrictions.append(term)
        for term in restrictions:
            try:
                space.restrict(term)
            except ValueError as exc:
                raise SatisfiabilityException(f"MLN is unsatisfiable: {exc}") from exc
        return others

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
                if not self.split_soft:
                    grounder.structure(formula)  # still reject non-conjunctive formulas
                continue
            for degree, term in self._soft_terms(grounder, formula):
                self.compatible_groundings += 1
                if term:
                    out.append((weight * degree, term))
                else:
                    self.log_offset += weight * degree
        return out

    def _soft_terms(self, grounder: ConjunctionGrounder, formula: Formula) -> Iterator[tuple[float, Term]]:
        """Yield the terms of the ground conjunctions of a soft formula the evidence allows, with their degrees.

        A ground conjunction's degree is 1, or under ``FuzzyLogic`` the least
        degree of truth of its literals on fuzzy atoms (the evidence gives them;
        a negated one has 1 minus it): pracmln's conjunction is the minimum of
        its literals, so with its other literals 0 or 1 it is that degree times
        whether they all hold.  The term is over those other literals.

        With ``split_soft``, a non-conjunctive formula's groundings are yielded
        as pairwise disjoint DNF terms: at most one term of a ground formula
        holds in any world, so ``w * [g] = sum of w * [term]`` exactly.
        """
        try:
            groundings = list(grounder.groundings(formula))
        except NotConjunctiveError:
            if not self.split_soft:
                raise
            self.split_formulas += 1
            for gf in formula.itergroundings(self.mrf, simplify=True):
                yield from ((1.0, term) for term in self._disjoint_terms(gf))
            return
        degrees = self.space.degrees
        for literals in groundings:
            degree = 1.0
            if degrees:
                fuzzy = [(a, positive) for a, positive in literals if a in degrees]
                if fuzzy:
                    degree = min(degrees[a] if positive else 1.0 - degrees[a] for a, positive in fuzzy)
                    literals = [literal for literal in literals if literal[0] not in degrees]
            term = self.space.term(literals)
            if term is not None:
                yield degree, term

    def _disjoint_terms(self, formula: Formula) -> list[Term]:
        """Return a ground formula as pairwise disjoint DNF terms under the evidence.

        The formula is a query, a split soft grounding or a negated hard
        formula; a defined atom is replaced by its definition.
        """
        terms = [self.space.term(d) for d in self._substitute(_dnf(formula))]
        return self.space.disjoint_terms([t for t in terms if t is not None])

    def _substitute(self, dnf: list[list[tuple[int, bool]]]) -> list[list[tuple[int, bool]]]:
        """Return the DNF with each literal on a defined atom replaced by the DNF of its definition.

        A negative literal is replaced by the DNF of the negated definition.
        """
        defined = self.definitions
        if not defined:
            return dnf
        out = []
        for literals in dnf:
            expanded: list[list[tuple[int, bool]]] = [[]]
            for atom, positive in literals:
                if atom in defined:
                    phi = defined[atom]
                    parts = _dnf(phi if positive else self.mrf.mln.logic.negate(phi))
                else:
                    parts = [[(atom, positive)]]
                expanded = [e + p for e in expanded for p in parts]
            out.extend(expanded)
        return out

    # -- steps 3 and 4: components, conditioning and sums --------------------------------

    def solve(self, route: str) -> dict:
        """Return each query's probability, summed along ``route``, and record the run's figures in ``stats``."""
        tally = components.Tally()
        query_terms = [terms for _, terms in self.queries]
        defined = {self.space.var_of_atom[atom] for atom in self.definitions}
        variables = [v for v in range(len(self.space.kinds)) if v not in defined]
        log_z, nums = components.solve(self.space, self.formulas, variables, query_terms, route, tally)
        if log_z == -math.inf:
            raise SatisfiabilityException("MLN is unsatisfiable: no world satisfies the evidence and the hard formulas")
        kinds = set(tally.routes) or {"combinations" if route == "auto" else route}
        self.stats = {
            "route": kinds.pop() if len(kinds) == 1 else "mixed",
            "fallback": self.split_formulas > 0,
            "definitions": len(self.definitions),
            "split_formulas": self.split_formulas,
            "components": len(tally.routes),
            "conditioned": tally.conditioned,
            "ground_formulas": len(self.formulas),
            "compatible_groundings": self.compatible_groundings,
            "combinations": tally.combinations,
            "log_partition": float(self.log_offset + log_z),
        }
        return {
            name: (0.0 if num == -math.inf else min(1.0, math.exp(num - log_z)))
            for (name, _), num in zip(self.queries, nums)
        }


@contextlib.contextmanager
def collector_paused() -> Iterator[None]:
    """Keep Python's cyclic garbage collector from running during one inference.

    Grounding allocates many small objects, which would trigger collections;
    each full one traverses pracmln's whole object graph (an MLN of thousands
    of formulas), costing several times the inference itself.  The collector
    is paused for the duration and resumed after it: what the inference
    allocated is then young and is examined by the next young collection,
    as any other garbage.  (``gc.freeze``, used before, parked every object in
    the permanent generation and gave them back to the oldest one, where the
    garbage of every query piled up: a long-running service grew without
    bound.)  Nothing happens when the program has the collector off itself.
    """
    paused = gc.isenabled()
    if paused:
        gc.disable()
    try:
        yield
    finally:
        if paused:
            gc.enable()


def _conjunction_literals(gf: Formula) -> list[tuple[int, bool]] | None:
    """Return the literals of a ground conjunction (or single literal), else None."""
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


def _dnf(gf: Formula) -> list[list[tuple[int, bool]]]:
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
        out: list[list[tuple[int, bool]]] = [[]]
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
