"""pracmln's world space, as FastExact counts it (thesis sections 2.4.7 and 5.1.3).

pracmln groups ground atoms into *variables*: a plain atom is a binary
variable; the atoms of a functional predicate (``!``) that differ only in the
functional argument form a block of which exactly one is true; for a
soft-functional predicate (``?``) at most one is true.  A world assigns one
*value code* to each variable:

* binary variable: ``0`` (false) or ``1`` (true);
* functional block of ``k`` atoms: the position ``0..k-1`` of the true atom;
* soft-functional block of ``k`` atoms: ``0..k-1``, or ``k`` for "none true".

A ground literal is therefore a :data:`Constraint` on one variable: either
``(True, code)`` -- the variable has this value -- or ``(False, codes)`` -- it
has none of these values.  Conjunctions of literals become
:data:`Term` dictionaries ``{variable: constraint}``, and the number of worlds
a term admits is a product of per-variable counts: exactly the worlds
pracmln's EnumerationAsk enumerates, counted without enumerating them.

Example::

    >>> space = WorldSpace.from_blocks([("binary", 1), ("mutex", 3)], [None] * 4)
    >>> term = space.term([(0, True), (2, False)])  # atom 0 true, atom 2 false
    >>> space.count_term(term), space.total_worlds()
    (2, 6)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

#: ``(True, code)``: the variable takes ``code``; ``(False, codes)``: it takes none of ``codes``.
Constraint = tuple
#: A conjunction of constraints, keyed by variable index.
Term = dict

BINARY, MUTEX, SOFT_MUTEX = "binary", "mutex", "softmutex"

#: a grounded pracmln ``MRF`` (pracmln has no type stubs)
MRF = Any


class UnsupportedEvidence(ValueError):
    """Evidence with degrees of truth strictly between 0 and 1 where FastExact cannot count it."""


@dataclass
class WorldSpace:
    """Variables, their value codes and the codes the evidence still allows."""

    kinds: list[str]
    sizes: list[int]  # number of value codes of each variable
    allowed: list[frozenset]  # codes allowed by the evidence (and hard conjunctions)
    var_of_atom: dict[int, int]
    code_of_atom: dict[int, int]
    #: the atoms of fuzzy predicates, each with its degree of truth from the evidence: not variables
    degrees: dict[int, float] = field(default_factory=dict)

    @classmethod
    def from_mrf(cls, mrf: MRF) -> WorldSpace:
        """Read variables and evidence from a grounded pracmln MRF.

        Under pracmln's ``FuzzyLogic`` an atom of a fuzzy predicate is given
        its degree of truth by the evidence (pracmln enumerates no value for
        it): it is kept in :attr:`degrees`, not made a variable.
        """
        from pracmln.logic.fuzzy import FuzzyLogic
        from pracmln.mln.mrfvars import BinaryVariable, FuzzyVariable, MutexVariable, SoftMutexVariable

        blocks, degrees = [], {}
        for var in mrf.variables:
            if isinstance(var, BinaryVariable):
                kind = BINARY
            elif isinstance(var, SoftMutexVariable):
                kind = SOFT_MUTEX
            elif isinstance(var, MutexVariable):
                kind = MUTEX
            elif (
                isinstance(var, FuzzyVariable)
                and isinstance(mrf.mln.logic, FuzzyLogic)
                and (degree := mrf.evidence[var.gndatoms[0].idx]) is not None
            ):
                degrees[var.gndatoms[0].idx] = float(degree)
                continue
            else:
                raise UnsupportedEvidence(
                    f"variable {var} of type {type(var).__name__} (fuzzy predicates) "
                    "cannot be counted; use fallback=True"
                )
            blocks.append((kind, [a.idx for a in var.gndatoms]))
        space = cls._build(blocks, mrf.evidence)
        space.degrees = degrees
        return space

    @classmethod
    def from_blocks(cls, blocks: Sequence[tuple[str, int]], evidence: Sequence) -> WorldSpace:
        """Build a space of consecutive atom indices, for tests and examples."""
        numbered, next_atom = [], 0
        for kind, n in blocks:
            numbered.append((kind, list(range(next_atom, next_atom + n))))
            next_atom += n
        return cls._build(numbered, evidence)

    @classmethod
    def _build(cls, blocks: Sequence[tuple[str, list[int]]], evidence: Sequence[float | None]) -> WorldSpace:
        kinds, sizes, allowed = [], [], []
        var_of_atom, code_of_atom = {}, {}
        for v, (kind, atoms) in enumerate(blocks):
            truths = [evidence[a] for a in atoms]
            for t in truths:
                if t is not None and t not in (0, 1):
                    raise UnsupportedEvidence(f"evidence value {t} is neither 0 nor 1; use fallback=True")
            if kind == BINARY:
                codes = {0, 1} if truths[0] is None else {int(truths[0])}
                var_of_atom[atoms[0]], code_of_atom[atoms[0]] = v, 1
                size = 2
            else:
                size = len(atoms) + (kind == SOFT_MUTEX)
                for j, a in enumerate(atoms):
                    var_of_atom[a], code_of_atom[a] = v, j
                true = [j for j, t in enumerate(truths) if t == 1]
                if len(true) > 1:
                    raise ValueError(
                        f"evidence makes two atoms of one functional block true: {[atoms[j] for j in true]}"
                    )
                if true:
                    codes = set(true)
                else:
                    codes = {j for j, t in enumerate(truths) if t is None}
                    if kind == SOFT_MUTEX:
                        codes.add(len(atoms))
            kinds.append(kind)
            sizes.append(size)
            allowed.append(frozenset(codes))
        return cls(kinds, sizes, allowed, var_of_atom, code_of_atom)

    # -- literals and constraints -------------------------------------------------

    def literal(self, atom: int, positive: bool) -> tuple[int, Constraint]:
        """Return the variable of a ground literal and the constraint the literal puts on it."""
        try:
            v, code = self.var_of_atom[atom], self.code_of_atom[atom]
        except KeyError:
            if atom in self.degrees:
                raise UnsupportedEvidence(
                    f"ground atom {atom} has a degree of truth, and FastExact counts one only in a "
                    "conjunction of a soft formula; use fallback=True"
                ) from None
            raise
        if self.kinds[v] == BINARY:
            return v, (True, code if positive else 0)
        return v, (True, code) if positive else (False, frozenset((code,)))

    def count(self, v: int, c: Constraint | None) -> int:
        """Count the allowed values of variable ``v`` satisfying ``c``."""
        allowed = self.allowed[v]
        if c is None:
            return len(allowed)
        if c[0]:
            return 1 if c[1] in allowed else 0
        return len(allowed) - len(c[1] & allowed)

    def codes(self, v: int, c: Constraint) -> frozenset:
        """Return the allowed codes of ``v`` that satisfy ``c``."""
        if c[0]:
            return frozenset((c[1],)) & self.allowed[v]
        return self.allowed[v] - c[1]

    @staticmethod
    def merge(a: Constraint, b: Constraint) -> Constraint | None:
        """Conjunction of two constraints on one variable (None: contradiction)."""
        if a[0] and b[0]:
            return a if a[1] == b[1] else None
        if a[0]:
            return None if a[1] in b[1] else a
        if b[0]:
            return None if b[1] in a[1] else b
        return (False, a[1] | b[1])

    def negate(self, v: int, c: Constraint) -> list[Constraint]:
        """Constraints whose disjunction is ``not c``; pairwise disjoint."""
        if self.kinds[v] == BINARY:
            return [(True, 1 - c[1])]
        if c[0]:
            return [(False, frozenset((c[1],)))]
        return [(True, code) for code in sorted(c[1])]

    def term(self, literals: Iterable[tuple[int, bool]]) -> Term | None:
        """Return the term of a conjunction of ground literals, simplified against the allowed values.

        Always-true constraints are dropped; None if the conjunction admits no
        world.
        """
        term: Term = {}
        for atom, positive in literals:
            v, c = self.literal(atom, positive)
            if v in term:
                merged = self.merge(term[v], c)
                if merged is None:
                    return None
                c = merged
            term[v] = c
        return self.simplify(term)

    def simplify(self, term: Term) -> Term | None:
        """Drop constraints every allowed value satisfies; None if one admits none."""
        out: Term = {}
        for v, c in term.items():
            n = self.count(v, c)
            if n == 0:
                return None
            if n < len(self.allowed[v]):
                out[v] = c
        return out

    def conjoin(self, a: Term, b: Term) -> Term | None:
        """Conjunction of two terms, or None when no world satisfies both."""
        if len(b) < len(a):
            a, b = b, a
        out = dict(b)
        for v, c in a.items():
            if v in out:
                c = self.merge(out[v], c)
                if c is None:
                    return None
            if self.count(v, c) == 0:
                return None
            out[v] = c
        return out

    def compatible(self, a: Term, b: Term) -> bool:
        """``conjoin(a, b) is not None``, without building the conjunction."""
        if len(b) < len(a):
            a, b = b, a
        merge, count = self.merge, self.count
        for v, c in a.items():
            other = b.get(v)
            if other is not None:
                c = merge(other, c)
                if c is None:
                    return False
            if count(v, c) == 0:
                return False
        return True

    def count_term(self, term: Term, variables: Iterable[int] | None = None) -> int:
        """Count the worlds over ``variables`` (default: all) satisfying ``term``."""
        variables = range(len(self.kinds)) if variables is None else variables
        total = 1
        for v in variables:
            total *= self.count(v, term.get(v))
        return total

    def total_worlds(self, variables: Iterable[int] | None = None) -> int:
        """Count the worlds over ``variables`` (default: all)."""
        return self.count_term({}, variables)

    def log_total_worlds(self, variables: Iterable[int]) -> float:
        """Return ln of the number of worlds over ``variables``."""
        return sum(math.log(len(self.allowed[v])) for v in variables)

    def restrict(self, term: Term) -> None:
        """Make a hard conjunction part of the evidence (thesis section 5.1)."""
        for v, c in term.items():
            codes = self.codes(v, c)
            if not codes:
                raise ValueError("hard conjunction contradicts the evidence")
            self.allowed[v] = codes

    def atom_truth(self, atom: int) -> int | None:
        """1 or 0 when the allowed values decide the atom, else None (also for a degree between 0 and 1)."""
        try:
            v, code = self.var_of_atom[atom], self.code_of_atom[atom]
        except KeyError:
            degree = self.degrees[atom]
            return int(degree) if degree in (0, 1) else None
        allowed = self.allowed[v]
        if self.kinds[v] == BINARY:
            return next(iter(allowed)) if len(allowed) == 1 else None
        if code not in allowed:
            return 0
        return 1 if len(allowed) == 1 else None

    def disjoint_terms(self, terms: Sequence[Term]) -> list[Term]:
        """Rewrite a disjunction of terms as pairwise disjoint terms.

        Overlapping DNF terms would count shared worlds twice (the thesis's
        code answers P(a(X)) = 0.717 instead of 2/3 under a hard ``a v b``);
        each term is split against the earlier ones on the constraints it
        does not already imply.
        """
        out: list[Term] = []
        for t in terms:
            pieces = [t]
            for prev in out:
                pieces = [q for p in pieces for q in self._subtract(p, prev)]
                if not pieces:
                    break
            out.extend(pieces)
        return out

    def _subtract(self, t: Term, prev: Term) -> list[Term]:
        """Disjoint terms covering the worlds of ``t`` that are not in ``prev``."""
        if self.conjoin(t, prev) is None:
            return [t]
        pieces, acc = [], dict(t)
        for v, c in prev.items():
            if v in acc and self.merge(acc[v], c) == acc[v]:
                continue  # acc already implies this constraint of prev
            for neg in self.negate(v, c):
                piece = self.conjoin(acc, {v: neg})
                if piece is not None:
                    pieces.append(piece)
            narrowed = self.conjoin(acc, {v: c})
            if narrowed is None:
                break
            acc = narrowed
        return pieces
