"""The improved conjunction grounder of thesis section 5.1.1 (table 5.2).

For a formula that is a conjunction of literals (equality constraints and
section-4.5-style negated existential quantifiers allowed), the grounder

1. determines, per literal, the candidate ground atoms that can satisfy it
   given the evidence and pracmln's functional (``!``) and soft-functional
   (``?``) constraints (a positive literal on a block whose value the
   evidence fixes elsewhere has no candidate);
2. grounds the literal with the fewest candidates first (re-evaluated after
   every binding);
3. takes variable values only from the intersection of the candidates of the
   literals that share the variable, using an index by argument position, so
   incompatible values are never tried;
4. expands a negated existential ``!(EXIST ?k,?v (cond ^ p(?d,?k,?v)))`` into
   the negated atoms of ``p`` whose arguments satisfy ``cond`` -- instead of
   pracmln's large disjunction.

Literals the evidence makes true are left out of the ground conjunction; a
grounding with a literal the evidence makes false is never produced.

:class:`ConjunctionGrounder` yields ground conjunctions as lists of
``(atom index, positive)``; :class:`FastExactGrounding` wraps it as a pracmln
grounding factory, so other pracmln code can use it like
``FastConjunctionGrounding``::

    >>> grounder = FastExactGrounding(mrf, formulas=mrf.formulas)  # doctest: +SKIP
    >>> for gf in grounder.itergroundings(): print(gf)             # doctest: +SKIP
"""

from __future__ import annotations

import weakref
from collections import defaultdict
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from pracmln.logic.common import Logic
from pracmln.mln.grounding.default import DefaultGroundingFactory

from .worldspace import WorldSpace

GroundConjunction = list  # of (atom index, positive)

#: pracmln objects (pracmln has no type stubs): a grounded MRF; a formula or ground
#: formula (or one of its parts: literal, equality, existential)
MRF = Any
Formula = Any
#: ``logic.isvar``: whether an argument is a variable (else a constant)
IsVar = Callable[[str], bool]
#: (atom index, atom arguments) of the ground atoms that can satisfy a literal
Candidates = list[tuple[int, tuple]]
#: :meth:`ConjunctionGrounder._parts`: literal patterns, equalities, negated existentials
Parts = tuple[list["_Pattern"], list[Formula], list["_NegatedExists"]]
#: :meth:`ConjunctionGrounder.structure`: the parts and the free variables with their domain names
Structure = tuple[list["_Pattern"], list[Formula], list["_NegatedExists"], list[tuple[str, str]]]


class NotConjunctiveError(ValueError):
    """A formula FastExact cannot count: not a conjunction of literals."""

    def __init__(self, formula: Formula, detail: str = "") -> None:
        self.formula = formula
        extra = f" ({detail})" if detail else ""
        super().__init__(
            f"FastExact needs formulas that are conjunctions of literals after "
            f"materialisation, but formula #{getattr(formula, 'idx', '?')} is not{extra}: "
            f"{formula}. Pass fallback=True to answer such MLNs by exact enumeration."
        )


class _Pattern:
    """A literal ``[!]p(t1..tn)`` whose terms are variables or constants.

    ``variables`` are its variable terms with their positions, ``names`` the
    set of them.
    """

    __slots__ = ("predname", "args", "positive", "variables", "names", "key")

    def __init__(self, predname: str, args: Iterable[str], positive: bool, isvar: IsVar) -> None:
        self.predname, self.args, self.positive = predname, tuple(args), positive
        self.variables = tuple((k, a) for k, a in enumerate(self.args) if isvar(a))
        self.names = frozenset(a for _, a in self.variables)
        self.key = (predname, self.args, positive)  # of its candidates when no variable is bound


class _NegatedExists:
    """``!(EXIST vars (equality condition ^ literal))`` (thesis section 4.5)."""

    __slots__ = ("variables", "literal", "condition")

    def __init__(self, variables: Iterable[str], literal: _Pattern, condition: list[Formula]) -> None:
        self.variables, self.literal, self.condition = set(variables), literal, condition


#: formula -> (patterns, equalities, negated existentials, free variables with domain
#: names); a formula's structure does not change with the evidence, so it is
#: analysed once (a memory's MLN answers many queries).
_STRUCTURE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: formula -> the literal that last falsified it (a memory's queries share most evidence)
_FALSIFIER: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


class ConjunctionGrounder:
    """Grounds conjunctive formulas over an MRF (thesis section 5.1.1)."""

    def __init__(self, mrf: MRF, space: WorldSpace | None = None) -> None:
        self.mrf = mrf
        self.logic = mrf.mln.logic
        self.space = space if space is not None else WorldSpace.from_mrf(mrf)
        self._atoms: dict[str, list[tuple[int, tuple]]] = defaultdict(list)
        for atom in mrf.gndatoms:
            self._atoms[atom.predname].append((atom.idx, tuple(atom.args)))
        #: (predicate, argument position) -> argument value -> the atoms with it there
        self._by_position: dict[tuple[str, int], dict[object, list[tuple[int, tuple]]]] = {}
        self._candidates: dict[tuple, list] = {}

    # -- candidate atoms (table 5.2) -----------------------------------------------

    def _matching(self, predname: str, args: tuple) -> list[tuple[int, tuple]]:
        """Return the atoms of ``predname`` whose arguments agree with the constants in ``args``.

        Variables match anything; a repeated variable must repeat.
        """
        isvar = self.logic.isvar
        fixed = [(i, a) for i, a in enumerate(args) if not isvar(a)]
        if fixed:
            pools = []
            for i, a in fixed:
                key = (predname, i)
                if key not in self._by_position:
                    index = defaultdict(list)
                    for entry in self._atoms[predname]:
                        index[entry[1][i]].append(entry)
                    self._by_position[key] = index
                pools.append(self._by_position[key].get(a, ()))
            pool = min(pools, key=len)
        else:
            pool = self._atoms[predname]
        repeated = _repeated_positions(args, isvar)
        return [
            (idx, atom_args)
            for idx, atom_args in pool
            if all(atom_args[i] == a for i, a in fixed) and all(atom_args[i] == atom_args[j] for i, j in repeated)
        ]

    def candidates(self, pattern: _Pattern, binding: dict) -> list[tuple[int, tuple]]:
        """Atoms that can satisfy ``pattern`` under ``binding`` and the evidence."""
        if binding and pattern.variables:
            args = tuple([binding.get(a, a) for a in pattern.args])
            key = (pattern.predname, args, pattern.positive)
        else:
            args, key = pattern.args, pattern.key
        cached = self._candidates.get(key)
        if cached is None:
            forbidden = 0 if pattern.positive else 1
            cached = [
                (idx, atom_args)
                for idx, atom_args in self._matching(pattern.predname, args)
                if self.space.atom_truth(idx) != forbidden
            ]
            self._candidates[key] = cached
        return cached

    # -- formula structure -----------------------------------------------------------

    def _parts(self, formula: Formula) -> Parts | None:
        """Split a formula into literal patterns, equalities and negated existentials."""
        patterns, equalities, negexists = [], [], []
        isvar = self.logic.isvar
        stack = [formula]
        while stack:
            f = stack.pop()
            if isinstance(f, Logic.Lit):  # the common case first
                patterns.append(_Pattern(f.predname, f.args, not f.negated, isvar))
            elif isinstance(f, Logic.Conjunction):
                stack.extend(reversed(f.children))
            elif isinstance(f, Logic.GroundLit):
                patterns.append(_Pattern(f.gndatom.predname, f.gndatom.args, not f.negated, isvar))
            elif isinstance(f, Logic.Equality):
                equalities.append(f)
            elif isinstance(f, Logic.TrueFalse):
                if f.truth() == 0:
                    return None
                if f.truth() != 1:
                    raise NotConjunctiveError(formula, "fuzzy truth constant")
            elif isinstance(f, Logic.Negation) and isinstance(f.children[0], Logic.Exist):
                negexists.append(self._negated_exists(formula, f.children[0]))
            else:
                raise NotConjunctiveError(formula, f"contains {type(f).__name__} {f}")
        return patterns, equalities, negexists

    def _negated_exists(self, formula: Formula, exist: Formula) -> _NegatedExists:
        body = exist.children[0]
        children = body.children if isinstance(body, Logic.Conjunction) else [body]
        literals = [c for c in children if isinstance(c, Logic.Lit)]
        condition = [c for c in children if not isinstance(c, Logic.Lit)]
        if len(literals) != 1 or not all(_is_equality_formula(c) for c in condition):
            raise NotConjunctiveError(
                formula, "a negated existential must hold exactly one literal and equality conditions"
            )
        lit = literals[0]
        pattern = _Pattern(lit.predname, lit.args, not lit.negated, self.logic.isvar)
        return _NegatedExists(exist.vars, pattern, condition)

    # -- grounding -------------------------------------------------------------------------

    def structure(self, formula: Formula) -> Structure | None:
        """Return the formula's literal patterns, equalities, negated existentials and free variables.

        The free variables come with their domain names.  None if the formula
        is constantly false.
        """
        try:
            return _STRUCTURE[formula]
        except KeyError:
            pass
        parts: Parts | Structure | None  # the parts, then the structure made of them
        parts = self._parts(formula)
        if parts is not None:
            patterns, equalities, negexists = parts
            isvar = self.logic.isvar
            bound = {a for a in {a for p in patterns for a in p.args} if isvar(a)}
            loose = {a for eq in equalities for a in eq.args if isvar(a)}
            for ne in negexists:
                loose.update(a for a in ne.literal.args if isvar(a) and a not in ne.variables)
            loose -= bound
            # only variables of equalities and negated existentials can be left
            # unbound by the literals; pracmln's vardoms() is slow, so ask it only then
            free = [(v, dom) for v, dom in formula.vardoms().items() if v in loose] if loose else []
            parts = (patterns, equalities, negexists, free)
        _STRUCTURE[formula] = parts
        return parts

    def _falsified(self, formula: Formula) -> bool:
        """Return whether ``formula`` is a conjunction of literals one of which no ground atom can satisfy.

        The ground atoms are those the evidence allows.  This is checked literal
        by literal, before (and instead of) analysing the whole formula: in a
        memory most formulas are about other tasks and fail on their first
        literal, ``name(?t,"OTHER-TASK")``.  A conjunction that passes has its
        structure recorded on the way.
        """
        known = _FALSIFIER.get(formula)
        if known is not None and not self.candidates(known, {}):
            return True  # the literal that falsified it under the previous evidence
        if not isinstance(formula, Logic.Conjunction):
            return False
        children = formula.children
        if not all(isinstance(child, Logic.Lit) for child in children):
            return False
        patterns = []
        isvar = self.logic.isvar
        for child in children:
            pattern = _Pattern(child.predname, child.args, not child.negated, isvar)
            if not self.candidates(pattern, {}):
                _FALSIFIER[formula] = pattern
                return True
            patterns.append(pattern)
        # what structure() finds for a conjunction of literals: all its variables are bound
        _STRUCTURE[formula] = (patterns, [], [], [])
        return False

    def groundings(self, formula: Formula) -> Iterator[GroundConjunction]:
        """Ground conjunctions of ``formula`` not falsified by the evidence."""
        if formula not in _STRUCTURE and self._falsified(formula):
            return
        structure = self.structure(formula)
        if structure is None:
            return
        patterns, equalities, negexists, free = structure
        free = [(v, self.mrf.domains.get(dom, [])) for v, dom in free]
        pending = [(pattern, self.candidates(pattern, {})) for pattern in patterns]
        if all(cands for _, cands in pending):
            yield from self._join(pending, equalities, negexists, free, {}, [])

    def _join(
        self,
        pending: list[tuple[_Pattern, Candidates]],
        equalities: list[Formula],
        negexists: list[_NegatedExists],
        free: Sequence[tuple[str, Sequence[str]]],
        binding: dict[str, str],
        chosen: list[tuple[int, bool]],
    ) -> Iterator[GroundConjunction]:
        """Extend ``binding`` by the literal with the fewest candidate atoms first.

        ``pending`` pairs each literal left with its candidates under
        ``binding``, so only the literals sharing a newly bound variable are
        looked up again.  A literal whose variables are all bound has at most
        one candidate, its ground atom: it is decided on the spot instead of at
        a level of its own (the same groundings, with fewer levels).
        """
        if not pending:
            yield from self._bind_free(equalities, negexists, free, binding, chosen)
            return
        best, fewest = 0, len(pending[0][1])
        for i in range(1, len(pending)):
            if len(pending[i][1]) < fewest:
                best, fewest = i, len(pending[i][1])
        pattern, best_cands = pending[best]
        rest = pending[:best] + pending[best + 1 :]
        unbound = [(k, term) for k, term in pattern.variables if term not in binding]
        bound_now = frozenset(term for _, term in unbound)
        for atom, atom_args in best_cands:
            new = dict(binding)
            for k, term in unbound:
                new[term] = atom_args[k]
            if equalities and not _equalities_hold(equalities, new, self.logic.isvar):
                continue
            decided = chosen + [(atom, pattern.positive)]
            updated = []
            for other, cands in rest:
                if not bound_now.isdisjoint(other.names):
                    cands = self.candidates(other, new)
                    if not cands:
                        break
                    if other.names <= new.keys():  # fully bound: its one atom
                        decided.append((cands[0][0], other.positive))
                        continue
                updated.append((other, cands))
            else:
                yield from self._join(updated, equalities, negexists, free, new, decided)

    def _bind_free(
        self,
        equalities: list[Formula],
        negexists: list[_NegatedExists],
        free: Sequence[tuple[str, Sequence[str]]],
        binding: dict[str, str],
        chosen: list[tuple[int, bool]],
    ) -> Iterator[GroundConjunction]:
        if free:
            (var, values), rest = free[0], free[1:]
            for value in values:
                new = dict(binding, **{var: value})
                if _equalities_hold(equalities, new, self.logic.isvar):
                    yield from self._bind_free(equalities, negexists, rest, new, chosen)
            return
        literals = list(chosen)
        for ne in negexists:
            expanded = self._expand_negated_exists(ne, binding)
            if expanded is None:
                return
            literals.extend(expanded)
        truth = self.space.atom_truth
        # the literals the evidence does not make true, each once (True == 1 for the truth values 0, 1, None)
        yield [literal for literal in dict.fromkeys(literals) if truth(literal[0]) != literal[1]]

    def _expand_negated_exists(self, ne: _NegatedExists, binding: dict) -> list[tuple[int, bool]] | None:
        """Return the negated atoms a negated existential stands for, under ``binding``.

        None when the evidence makes one of them true.
        """
        isvar = self.logic.isvar
        pattern = ne.literal
        args = tuple(binding.get(a, a) for a in pattern.args)
        out = []
        for atom, atom_args in self._matching(pattern.predname, args):
            inner = dict(binding)
            for term, value in zip(args, atom_args):
                if isvar(term):
                    inner[term] = value
            if all(_eval_equality(c, inner, isvar) for c in ne.condition):
                truth = self.space.atom_truth(atom)
                if truth == int(pattern.positive):
                    return None
                out.append((atom, not pattern.positive))
        return out


class FastExactGrounding(DefaultGroundingFactory):
    """A pracmln grounding factory backed by :class:`ConjunctionGrounder`.

    It yields pracmln ground formulas (conjunctions of ground literals, or
    ``TrueFalse`` constants for groundings the evidence makes true) for
    conjunctive formulas and raises :class:`NotConjunctiveError` otherwise.
    """

    def _itergroundings(self, simplify: bool = True, unsatfailure: bool = False) -> Iterator[Formula]:
        logic, mln = self.mrf.mln.logic, self.mrf.mln
        grounder = ConjunctionGrounder(self.mrf)
        for formula in self.formulas:
            for literals in grounder.groundings(formula):
                if not literals:
                    yield logic.true_false(1, mln=mln, idx=formula.idx)
                    continue
                lits = [logic.gnd_lit(self.mrf.gndatom(a), not positive, mln=mln) for a, positive in literals]
                yield (lits[0] if len(lits) == 1 else logic.conjunction(lits, mln=mln, idx=formula.idx))


def _repeated_positions(args: Sequence[str], isvar: IsVar) -> list[tuple[int, int]]:
    first: dict[str, int] = {}
    pairs = []
    for i, a in enumerate(args):
        if isvar(a):
            if a in first:
                pairs.append((first[a], i))
            else:
                first[a] = i
    return pairs


def _is_equality_formula(f: Formula) -> bool:
    if isinstance(f, Logic.Equality):
        return True
    if isinstance(f, (Logic.Conjunction, Logic.Disjunction, Logic.Negation)):
        return all(_is_equality_formula(c) for c in f.children)
    return False


def _eval_equality(f: Formula, binding: dict, isvar: IsVar) -> bool:
    """Truth of an equality-only formula under a complete binding."""
    if isinstance(f, Logic.Equality):
        a, b = (binding.get(x, x) for x in f.args)
        return (a != b) if f.negated else (a == b)
    if isinstance(f, Logic.Negation):
        return not _eval_equality(f.children[0], binding, isvar)
    values = (_eval_equality(c, binding, isvar) for c in f.children)
    return all(values) if isinstance(f, Logic.Conjunction) else any(values)


def _equalities_hold(equalities: Iterable[Formula], binding: dict, isvar: IsVar) -> bool:
    """Return False only when an equality whose arguments are bound is violated."""
    for eq in equalities:
        a, b = (binding.get(x, x) for x in eq.args)
        if isvar(a) or isvar(b):
            continue
        if (a == b) == bool(eq.negated):
            return False
    return True
