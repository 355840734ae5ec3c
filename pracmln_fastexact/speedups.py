"""Exact, faster versions of pracmln hot spots that every query runs.

``MLN.materialize`` for MLNs without formula templates, ``MLN.ground`` for
materialised MLNs, ``MRF._materialize_weights`` for numeric weights,
``MRF.set_evidence`` when the evidence it is given already holds, and
``MRF.evidence_dicti``.

pracmln's ``MLNQuery.run()`` calls ``MLN.materialize(db)`` before every
inference, whatever the method.  pracmln 1.2.4 builds the materialised MLN by
copying the MLN, copying that copy, throwing the second copy's formulas away
and re-creating every formula as a "template variant": three formula copies,
each literal re-validated through several predicate lookups, where an MLN
without templates (no ``+?x`` variables, no ``*`` literals) needs one plain
copy.  On the final-design memories of thesis section 4.6 that is most of a
query's time (about 2 s of 2.6 s at 5,000 formulas), for EnumerationAsk and
FastExact alike.

:func:`materialize` returns the same MLN as pracmln's -- same predicates,
domains, formulas in the same order with the same indices, weights, fixed
weights and (empty) unique template variables -- from a single copy in which
formulas made of literals, (in)equalities, conjunctions, disjunctions,
negations and implications are cloned directly, with the garbage collector
paused.  Other MLNs -- with templates, existentials, or a predicate whose domain
is unknown (pracmln's code for that case calls ``MLN.rmf``, which does not
exist) -- go to pracmln's original unchanged.

Every ground MRF then evaluates each formula's weight text with ``eval`` and
two regular expressions (``MRF._materialize_weights``), 25 microseconds a
formula; :func:`materialize_weights` converts plain numbers (``40.5``,
``-1e-3``, floats) with ``float`` -- the same value -- and leaves every other
weight (``log(0.9)``, ``$w``, ``domSize(x)``) to pracmln's code.

``Inference.__init__`` finally re-asserts the value of every variable the
evidence determines, through ``MRF.set_evidence``, which enumerates all values
of the variable for each of its atoms -- quadratic in the size of a
functional block (a memory's ``propertyValue`` block has one atom per value
seen).  :func:`set_evidence` returns at once when every atom it is given
already has that truth value and each of their variables holds one complete,
valid value: then pracmln's version changes nothing and raises nothing.
The same loop asks ``MRF.evidence_dicti()`` for a fresh dictionary of all
atoms' evidence once per variable, which makes it quadratic in the number of
ground atoms (a query naming 200 designator properties has 40,000);
:func:`evidence_dicti` returns a read-only mapping over the evidence vector
instead, in constant time: every caller in pracmln only reads it (``[i]``,
``.get(i)``) before the evidence changes.  For the same reason
:func:`itervalues` reads an evidence list through that view where
pracmln's copies it into a dict each time, and :func:`mutex_valuecount`
counts a functional block's values without building them.

The formula copies it makes are :func:`~pracmln_fastexact.formula_builders.clone`'s;
the builders of a question's MLN live in :mod:`pracmln_fastexact.formula_builders`,
which patches nothing.

Example::

    >>> import pracmln_fastexact              # installs this patch
    >>> from pracmln import MLN
    >>> mln = MLN(grammar='StandardGrammar')
    >>> mln << 'p(x)'
    >>> mln << '1.5 p(A) ^ !p(B)'
    >>> m = mln.materialize()
    >>> m is mln, [str(f) for f in m.formulas], m.weights, m._materialized
    (False, ['p(A) ^ !p(B)'], ['1.5'], True)
"""

from __future__ import annotations

import copy
import gc
import itertools
import re
from collections.abc import Iterator, Mapping
from typing import Any

from pracmln.logic.fuzzy import FuzzyLogic
from pracmln.mln.base import MLN
from pracmln.mln.constants import HARD
from pracmln.mln.errors import MRFValueException
from pracmln.mln.mrf import MRF
from pracmln.mln.mrfvars import BinaryVariable, MRFVariable, MutexVariable, SoftMutexVariable
from pracmln.mln.util import mergedom

from .formula_builders import Unsupported, clone

ORIGINAL = MLN.materialize


def copy_mln(self: MLN) -> tuple[MLN, set[str]]:
    """``MLN.copy`` for a template-free MLN, and the predicates its formulas use.

    Raises :class:`~pracmln_fastexact.formula_builders.Unsupported` for a
    template or a formula with other node types.
    """
    mln_ = MLN(logic=self.logic.__class__.__name__, grammar=self.logic.grammar.__class__.__name__)
    for pred in self.iterpreds():
        mln_.predicate(copy.copy(pred))
    mln_.domain_decls = list(self.domain_decls)
    used: set[str] = set()
    mln_._formulas = [clone(f, mln_, i, used) for i, f in enumerate(self._formulas)]
    mln_.weights = list(self.weights)
    mln_.fixweights = list(self.fixweights)
    # pracmln's template expansion re-adds each formula without unique template variables
    mln_._unique_templvars = [[] for _ in self._formulas]
    mln_.domains = dict(self.domains)
    mln_.vars = dict(self.vars)
    mln_._probreqs = list(self.probreqs)
    mln_.fuzzypreds = list(self.fuzzypreds)
    return mln_, used


def materialize(self: MLN, *dbs: Any) -> MLN:
    """``MLN.materialize`` with one formula copy for template-free MLNs."""
    fulldomain = mergedom(self.domains, *[db.domains for db in dbs])
    if any(dom not in fulldomain for pred in self.iterpreds() for dom in pred.argdoms):
        return ORIGINAL(self, *dbs)
    paused = gc.isenabled()
    gc.disable()  # the copy allocates a few objects per literal, none of them garbage
    try:
        mln_, used = copy_mln(self)
    except Unsupported:
        mln_ = None
    finally:
        if paused:
            gc.enable()
    if mln_ is None:
        return ORIGINAL(self, *dbs)
    for name in [name for name in mln_._predicates if name not in used]:
        del mln_._predicates[name]
    mln_._materialized = True
    return mln_


ORIGINAL_GROUND = MLN.ground


def ground(self: MLN, db: Any) -> MRF:
    """Ground a materialised MLN as ``MLN.ground`` does, making and naming each ground atom once.

    The result is the same MRF -- ground atoms and
    variables in pracmln's order, with the same indices, the same evidence --
    with each ground atom made and named once (pracmln makes each twice and
    names it three times; a memory's question has hundreds of atoms).
    """
    if not self._materialized:
        return ORIGINAL_GROUND(self, db)
    mrf = MRF(self, db)
    atoms, atoms_by_idx = mrf._gndatoms, mrf._gndatoms_by_idx
    variables, variable_of_atom = mrf._variables, mrf._variables_by_gndatomidx
    make_atom = self.logic.gnd_atom
    for predicate in self.predicates:
        name = predicate.name
        for args in itertools.product(*(mrf.domains.get(dom) or () for dom in predicate.argdoms)):
            atom = make_atom(name, args, self)
            text = str(atom)
            if text in atoms:
                continue
            mrf._evidence.append(None)
            atom.idx = len(atoms)
            atoms[text] = atoms_by_idx[atom.idx] = atom
            varname = predicate.varname(atom)
            variable = variables.get(varname)
            if variable is None:
                variable = predicate.tovariable(mrf, varname)
                variables[variable.name] = variable
                mrf._variables_by_idx[variable.idx] = variable
            variable.gndatoms.append(atom)
            variable_of_atom[atom.idx] = variable
    evidence = {atom: value for atom, value in db.evidence.items() if mrf.gndatom(atom) is not None}
    mrf.set_evidence(evidence, erase=False)
    return mrf


ORIGINAL_WEIGHTS = MRF._materialize_weights

# a Python number literal that float() reads as eval() does (no leading zeros
# in integers: eval rejects "012")
_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.\d*|\.\d+|\d+(?=[eE]))(?:[eE][+-]?\d+)?|0|[1-9]\d*)\Z")


def _plain_number(weight: Any) -> float | None:
    if type(weight) is float:
        return weight
    if type(weight) is int:
        return float(weight)
    if type(weight) is str and _NUMBER.match(weight):
        # an integer literal evaluates to an int first: "-0" is 0.0, not -0.0
        return float(weight) if any(c in weight for c in ".eE") else float(int(weight))
    return None


def materialize_weights(self: MRF, verbose: bool = False) -> None:
    """``MRF._materialize_weights`` with plain numbers converted directly."""
    rest = []
    for formula in self.formulas:
        weight = formula.weight
        if weight is None or weight == HARD:
            continue
        value = _plain_number(weight)
        if value is None:
            rest.append(formula)
        else:
            formula.weight = value
    if rest:  # expressions: pracmln's evaluation, on these formulas only
        formulas, self.formulas = self.formulas, rest
        try:
            ORIGINAL_WEIGHTS(self, verbose)
        finally:
            self.formulas = formulas


ORIGINAL_SET_EVIDENCE = MRF.set_evidence


class EvidenceView(Mapping):
    """Atom index -> evidence, read from the MRF's evidence vector as it is now."""

    __slots__ = ("_evidence",)

    def __init__(self, evidence: list) -> None:
        self._evidence = evidence

    def __getitem__(self, index: int) -> float | None:
        """Return the evidence of the atom at ``index``; raise KeyError for anything but an atom index."""
        if type(index) is not int or not 0 <= index < len(self._evidence):
            raise KeyError(index)
        return self._evidence[index]

    def __iter__(self) -> Iterator[int]:
        """Iterate over the atom indices."""
        return iter(range(len(self._evidence)))

    def __len__(self) -> int:
        """Return the number of atoms."""
        return len(self._evidence)


def _holds(mrf: MRF, variable: Any) -> bool:
    """Return whether the variable's atoms all have evidence and form one valid value."""
    values = [mrf._evidence[atom.idx] for atom in variable.gndatoms]
    if None in values or any(v not in (0, 1) for v in values):
        return False
    if type(variable) is BinaryVariable:
        return True
    if type(variable) is MutexVariable:
        return sum(values) == 1
    if type(variable) is SoftMutexVariable:
        return sum(values) <= 1
    return False


def _block_template(variable: Any, atom: Any, value: int) -> list:
    """Return what pracmln's ``set_evidence`` derives for a (soft) mutex block from one atom's 0/1 value.

    That is, for every atom of the block, the value all of the block's values
    consistent with the given one agree on (None where they differ).
    """
    if value == 1:
        return [1 if a is atom else 0 for a in variable.gndatoms]
    if type(variable) is MutexVariable and len(variable.gndatoms) == 2:
        return [0 if a is atom else 1 for a in variable.gndatoms]
    return [0 if a is atom else None for a in variable.gndatoms]


def _set_block_evidence(self: MRF, atomvalues: dict) -> bool:
    """Do pracmln's ``set_evidence`` for binary atoms and 0/1 values of (soft) mutex blocks, in linear time.

    The time is linear in the block instead of quadratic.  For anything else
    nothing is done and the result is False.
    """
    resolved = {}
    for key, value in dict(atomvalues).items():
        if value in (True, False):
            atomvalues[key] = value = int(value)
        atom = self.gndatom(key)
        if atom is None:
            return False
        resolved[str(atom)] = (atom, value)
    for atom, value in resolved.values():
        kind = type(self.variable(atom))
        if kind is BinaryVariable or kind is SoftMutexVariable and value in (0, 1):
            continue
        if not (kind is MutexVariable and (value == 1 or value == 0 and len(self.variable(atom).gndatoms) >= 2)):
            return False  # pracmln raises for a one-atom mutex block set to 0; let it
    for name, (atom, value) in resolved.items():
        variable = self.variable(atom)
        if type(variable) is BinaryVariable:
            self._evidence[atom.idx] = value
            continue
        for other, val in zip(variable.gndatoms, _block_template(variable, atom, value)):
            current = self._evidence[other.idx]
            if current is not None and val is not None and current != val:
                raise MRFValueException(
                    f'Contradictory evidence in variable {variable.name}: {name} = {current} vs. {val}'
                )
            if current is None and val is not None:
                self._evidence[other.idx] = val
    return True


def set_evidence(self: MRF, atomvalues: dict, erase: bool = False, cw: bool = False) -> None:
    """Set evidence as ``MRF.set_evidence`` does, returning at once when the evidence already holds.

    It is linear in the size of a functional block where pracmln is quadratic.
    """
    if not erase and not cw and not isinstance(self.mln.logic, FuzzyLogic):
        holds, checked = True, set()
        for key, value in atomvalues.items():
            if value in (True, False):  # pracmln normalises the caller's dict, too
                atomvalues[key] = value = int(value)
            atom = self.gndatom(key)
            if atom is None or self._evidence[atom.idx] != value:
                holds = False
                break
            variable = self.variable(atom)
            if id(variable) not in checked:  # a variable's value is checked once, not once per atom
                if not _holds(self, variable):
                    holds = False
                    break
                checked.add(id(variable))
        if holds or _set_block_evidence(self, atomvalues):
            return
    ORIGINAL_SET_EVIDENCE(self, atomvalues, erase, cw)


ORIGINAL_EVIDENCE_DICTI = MRF.evidence_dicti
ORIGINAL_ITERVALUES = MRFVariable.itervalues


def itervalues(
    self: MRFVariable, evidence: Mapping[int, float | None] | list[float | None] | None = None
) -> Iterator[tuple[int, tuple]]:
    """Yield what ``MRFVariable.itervalues`` yields, reading an evidence *list* through an :class:`EvidenceView`.

    The list is not copied into a dict on every call.
    """
    if type(evidence) is list:
        evidence = EvidenceView(evidence)
    for values in self._itervalues(evidence):
        yield self.valueidx(values), values


ORIGINAL_MUTEX_VALUECOUNT = MutexVariable.valuecount


def mutex_valuecount(
    self: MutexVariable, evidence: Mapping[int, float | None] | list[float | None] | None = None
) -> int:
    """Count the values a functional block can take under ``evidence``, as ``MutexVariable.valuecount`` does.

    They are counted from its atoms' evidence in one pass where pracmln builds
    every value (a tuple per atom, quadratic in the block; ``Inference`` asks
    it of every variable), with pracmln's errors.
    """
    if evidence is None:
        return len(self.gndatoms)
    if type(evidence) is list:
        evidence = EvidenceView(evidence)
    # a list was wrapped just above, but mypy narrows `type(evidence) is list` only where it holds
    pattern = [evidence.get(atom.idx, None) for atom in self.gndatoms]  # type: ignore[union-attr]
    trues = sum(x for x in pattern if x == 1)
    if trues > 1:
        raise MRFValueException(f"More than one ground atom in mutex variable is true: {self}")
    if trues == 1:
        return 1
    if all(x == 0 for x in pattern):
        raise MRFValueException(f"Illegal value for a MutexVariable {self}: {pattern}")
    return sum(1 for x in pattern if x is None)


def evidence_dicti(self: MRF) -> EvidenceView:
    """Return ``MRF.evidence_dicti`` as a read-only view of the evidence vector.

    It maps atom index -> evidence (None included).
    """
    return EvidenceView(self._evidence)


def install() -> None:
    """Install the speed-ups in pracmln.

    They are :func:`materialize`, :func:`ground`, :func:`materialize_weights`,
    :func:`set_evidence`, :func:`evidence_dicti`, :func:`itervalues` and
    :func:`mutex_valuecount`.
    """
    MLN.materialize = materialize
    MLN.ground = ground
    MRF._materialize_weights = materialize_weights
    MRF.set_evidence = set_evidence
    MRF.evidence_dicti = evidence_dicti
    MRFVariable.itervalues = itervalues
    MutexVariable.valuecount = mutex_valuecount


def uninstall() -> None:
    """Restore pracmln's own versions (``benchmarks/`` compare with them)."""
    MLN.materialize = ORIGINAL
    MLN.ground = ORIGINAL_GROUND
    MRF._materialize_weights = ORIGINAL_WEIGHTS
    MRF.set_evidence = ORIGINAL_SET_EVIDENCE
    MRF.evidence_dicti = ORIGINAL_EVIDENCE_DICTI
    MRFVariable.itervalues = ORIGINAL_ITERVALUES
    MutexVariable.valuecount = ORIGINAL_MUTEX_VALUECOUNT
