"""Exact, faster versions of pracmln hot spots that every query runs.

``MLN.materialize`` for MLNs without formula templates,
``MRF._materialize_weights`` for numeric weights, ``MRF.set_evidence`` when
the evidence it is given already holds, and ``MRF.evidence_dicti``.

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
atoms' evidence once per variable; :func:`evidence_dicti` builds the same
dictionary in C (``dict(enumerate(...))``) instead of a Python loop.

Example::

    >>> import pracmln_fastexact              # installs this patch
    >>> from pracmln import MLN
    >>> mln = MLN(grammar='StandardGrammar')
    >>> mln << 'p(x)'
    >>> mln << '1.5 p(A) ^ !p(B)'
    >>> m = mln.materialize()
    >>> m is mln, [str(f) for f in m.formulas], m.weights, m._materialized
    (False, ['p(A) ^ !p(B)'], [1.5], True)
"""
from __future__ import annotations

import copy
import gc
import re
from typing import Any, Optional

from pracmln.logic.common import Logic
from pracmln.logic.fuzzy import FuzzyLogic
from pracmln.mln.base import MLN
from pracmln.mln.constants import HARD
from pracmln.mln.mrf import MRF
from pracmln.mln.mrfvars import BinaryVariable, MutexVariable, SoftMutexVariable
from pracmln.mln.util import mergedom

ORIGINAL = MLN.materialize

# node types whose whole state is _mln, _idx and _children (literals and equalities:
# _negated, _args and the literals' _predname)
_CONNECTIVES = (Logic.Conjunction, Logic.Disjunction, Logic.Negation, Logic.Implication,
                Logic.Biimplication)


class _Unsupported(Exception):
    """A formula template, or a formula type this module does not clone:
    leave the MLN to pracmln's materialize."""


def _clone(node: Any, mln: MLN, idx: int | None, used: set[str]) -> Any:
    """What ``node.copy(mln=mln, idx=idx)`` returns, without re-validating each
    literal; collects the predicate names into ``used``."""
    state = node.__dict__.copy()
    state["_mln"], state["_idx"] = mln, idx
    if isinstance(node, (Logic.Lit, Logic.Equality)):
        args = state["_args"] = list(state["_args"])
        if state["_negated"] == 2:
            raise _Unsupported("template")
        for arg in args:
            if arg[:1] == "+":
                raise _Unsupported("template")
        if "_predname" in state:
            used.add(state["_predname"])
    elif isinstance(node, _CONNECTIVES):
        state["_children"] = [_clone(child, mln, None, used) for child in state["_children"]]
    else:   # existentials, truth constants, literal groups
        raise _Unsupported(type(node).__name__)
    clone = object.__new__(type(node))
    clone.__dict__ = state
    return clone


def copy_mln(self: MLN) -> tuple[MLN, set[str]]:
    """``MLN.copy`` for a template-free MLN, and the predicates its formulas use.

    Raises ``_Unsupported`` for a template or a formula with other node types."""
    mln_ = MLN(logic=self.logic.__class__.__name__, grammar=self.logic.grammar.__class__.__name__)
    for pred in self.iterpreds():
        mln_.predicate(copy.copy(pred))
    mln_.domain_decls = list(self.domain_decls)
    used: set[str] = set()
    mln_._formulas = [_clone(f, mln_, i, used) for i, f in enumerate(self._formulas)]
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
    gc.disable()    # the copy allocates a few objects per literal, none of them garbage
    try:
        mln_, used = copy_mln(self)
    except _Unsupported:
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


ORIGINAL_WEIGHTS = MRF._materialize_weights

# a Python number literal that float() reads as eval() does (no leading zeros
# in integers: eval rejects "012")
_NUMBER = re.compile(r"[+-]?(?:(?:\d+\.\d*|\.\d+|\d+(?=[eE]))(?:[eE][+-]?\d+)?|0|[1-9]\d*)\Z")


def _plain_number(weight: Any) -> Optional[float]:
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
    if rest:    # expressions: pracmln's evaluation, on these formulas only
        formulas, self.formulas = self.formulas, rest
        try:
            ORIGINAL_WEIGHTS(self, verbose)
        finally:
            self.formulas = formulas


ORIGINAL_SET_EVIDENCE = MRF.set_evidence


def _holds(mrf: MRF, variable: Any) -> bool:
    """The variable's atoms all have evidence and form one valid value."""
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


def set_evidence(self: MRF, atomvalues: dict, erase: bool = False, cw: bool = False) -> None:
    """``MRF.set_evidence``, returning at once when the evidence already holds."""
    if not erase and not cw and not isinstance(self.mln.logic, FuzzyLogic):
        holds = True
        for key, value in atomvalues.items():
            if value in (True, False):      # pracmln normalises the caller's dict, too
                atomvalues[key] = value = int(value)
            atom = self.gndatom(key)
            if atom is None or self._evidence[atom.idx] != value or not _holds(self, self.variable(atom)):
                holds = False
                break
        if holds:
            return
    ORIGINAL_SET_EVIDENCE(self, atomvalues, erase, cw)


ORIGINAL_EVIDENCE_DICTI = MRF.evidence_dicti


def evidence_dicti(self: MRF) -> dict:
    """``MRF.evidence_dicti``: a new dict atom index -> evidence (None included)."""
    return dict(enumerate(self._evidence))


def install() -> None:
    """Install :func:`materialize`, :func:`materialize_weights`,
    :func:`set_evidence` and :func:`evidence_dicti` in pracmln."""
    MLN.materialize = materialize
    MRF._materialize_weights = materialize_weights
    MRF.set_evidence = set_evidence
    MRF.evidence_dicti = evidence_dicti


def uninstall() -> None:
    """Restore pracmln's own versions (``benchmarks/`` compare with them)."""
    MLN.materialize = ORIGINAL
    MRF._materialize_weights = ORIGINAL_WEIGHTS
    MRF.set_evidence = ORIGINAL_SET_EVIDENCE
    MRF.evidence_dicti = ORIGINAL_EVIDENCE_DICTI
