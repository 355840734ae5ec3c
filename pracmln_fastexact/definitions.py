"""Defined atoms: eliminating hard definitions ``a <=> phi`` before counting.

Beyond the thesis.  MLNs often define an aggregate atom by a hard
biimplication, as pracmln's meals example does with
``usesAnyIn(p,u,m) <=> (EXIST g (usesAnyForIn(p,u,g,m)))``.  A ground
definition ``a <=> phi`` whose atom ``a`` is binary, unknown, absent from
``phi`` and absent from every other ground formula fixes ``a`` in each world
as the truth of ``phi``: summing over ``a`` gives exactly one world for each
assignment of the other atoms.  So

* ``Z`` is unchanged when the definition and ``a`` are removed, and
* a query that mentions ``a`` counts the same worlds as the query with ``a``
  replaced by ``phi``.

Removing definitions matters because their DNF couples everything ``phi``
mentions: in meals, 13 ``usesAnyForIn`` atoms per utensil that otherwise
belong to 13 independent components.  #SAT preprocessors eliminate defined
variables for the same reason (Lagniez and Marquis, "Preprocessing for
propositional model counting", AAAI 2014).

    >>> split_definition(gf, mrf.evidence)   # doctest: +SKIP
    (17, <phi>)
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from typing import Any

from pracmln.logic.common import Logic

from .worldspace import BINARY, WorldSpace

#: a pracmln ground formula (pracmln has no type stubs)
GroundFormula = Any


def split_definition(gf: GroundFormula, evidence: Sequence[float | None]) -> tuple[int, object] | None:
    """Return ``(atom index, phi)`` when an *unsimplified* ground formula defines an atom, else None.

    The formula must read ``a <=> phi`` or ``phi <=> a`` with ``a`` unknown in
    the evidence and not in ``phi`` (``!a <=> phi`` gives ``phi`` negated);
    ``phi`` is returned simplified by the evidence.

    pracmln's own simplification rewrites a biimplication as a conjunction of
    two disjunctions, so definitions are recognised before it runs.
    """
    if not isinstance(gf, Logic.Biimplication) or len(gf.children) != 2:
        return None
    for side, other in ((0, 1), (1, 0)):
        lit = gf.children[side]
        if isinstance(lit, Logic.GroundLit):
            atom, negated = lit.gndatom, lit.negated
        elif isinstance(lit, Logic.GroundAtom):
            atom, negated = lit, False
        else:
            continue
        phi = gf.children[other]
        if evidence[atom.idx] is not None or any(a.idx == atom.idx for a in phi.gndatoms()):
            continue
        phi = phi.simplify(evidence)
        return atom.idx, (phi.mln.logic.negate(phi) if negated else phi)
    return None


def find(hard_groundings: Sequence[tuple], space: WorldSpace, used_variables: set) -> dict:
    """Return the eliminable definitions among non-conjunctive hard ground formulas.

    ``hard_groundings`` are ``(simplified ground formula, split_definition
    result or None)`` pairs; ``used_variables`` the variables of every other
    formula (the soft ground formulas).  An atom is eliminated only when it is
    binary, still open, and occurs in no other formula.  Returns
    ``{atom index: (simplified definition, phi)}``.
    """
    occurrences = Counter(i for gf, _ in hard_groundings for i in {a.idx for a in gf.gndatoms()})
    found = {}
    for gf, split in hard_groundings:
        if split is None:
            continue
        atom, phi = split
        v = space.var_of_atom[atom]
        if (
            space.kinds[v] == BINARY
            and len(space.allowed[v]) == 2
            and occurrences[atom] == 1
            and v not in used_variables
        ):
            found[atom] = (gf, phi)
    return found
