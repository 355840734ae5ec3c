"""Building the MLN of one question from formula objects, fast (no patching).

For a large memory, whose every question has an MLN of its own few formulas
(:mod:`queries.formula_index`), :func:`conjunction_of_atoms` builds a
final-design formula without pracmln's per-literal validation,
:func:`with_formulas` makes the materialised MLN of chosen formulas without
copying them (each formula object is attached to the MLN of the query at
hand), and :func:`copy_formula` ties a query parsed once to each of these
MLNs.  :func:`clone` is the one formula copy, shared with
:mod:`pracmln_fastexact.speedups`'s ``MLN.materialize``.  Nothing here changes
pracmln: these are functions a caller uses, not replacements of its methods.

Example::

    >>> import pracmln_fastexact
    >>> from pracmln import MLN
    >>> mln = MLN(grammar='StandardGrammar')
    >>> mln << 'p(x, y)'
    >>> f = conjunction_of_atoms(mln, [('p', ['A', 'B']), ('p', ['B', 'A'])])
    >>> str(f), str(copy_formula(f, mln)), len(with_formulas(mln, [f], [2.0], {'x': ['A', 'B']}).formulas)
    ('p(A,B) ^ p(B,A)', 'p(A,B) ^ p(B,A)', 1)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pracmln.logic.common import Logic
from pracmln.mln.base import MLN

# node types whose whole state is _mln, _idx and _children (literals and equalities:
# _negated, _args and the literals' _predname)
_CONNECTIVES = (Logic.Conjunction, Logic.Disjunction, Logic.Negation, Logic.Implication, Logic.Biimplication)


class Unsupported(Exception):
    """A formula template, or a formula type this module does not clone.

    Raised to leave the MLN to pracmln's materialize.
    """


def clone(node: Any, mln: MLN, idx: int | None, used: set[str]) -> Any:
    """Return what ``node.copy(mln=mln, idx=idx)`` returns, without re-validating each literal.

    The predicate names are collected into ``used``.
    """
    state = node.__dict__.copy()
    state["_mln"], state["_idx"] = mln, idx
    if isinstance(node, (Logic.Lit, Logic.Equality)):
        args = state["_args"] = list(state["_args"])
        if state["_negated"] == 2:
            raise Unsupported("template")
        for arg in args:
            if arg[:1] == "+":
                raise Unsupported("template")
        if "_predname" in state:
            used.add(state["_predname"])
    elif isinstance(node, _CONNECTIVES):
        state["_children"] = [clone(child, mln, None, used) for child in state["_children"]]
    else:  # existentials, truth constants, literal groups
        raise Unsupported(type(node).__name__)
    copied = object.__new__(type(node))
    copied.__dict__ = state
    return copied


def conjunction_of_atoms(mln: MLN, atoms: Sequence[tuple[str, Sequence[str]]]) -> Any:
    """Build the conjunction of the positive atoms ``(p, args)`` as pracmln does, at a fraction of the cost.

    The result is what ``logic.conjunction([logic.lit(False, p, list(args),
    mln=mln) ...], mln=mln)`` builds, but each predicate and its arity are
    checked once against ``mln`` instead of through pracmln's literal
    constructor.
    """
    if len(atoms) < 2:
        raise ValueError("a conjunction needs at least two atoms (as pracmln's)")
    logic = type(mln.logic)
    literals = []
    for predname, args in atoms:
        predicate = mln._predicates.get(predname)
        if predicate is None or len(predicate.argdoms) != len(args):
            raise ValueError(f"{predname}({', '.join(args)}) does not fit the MLN's predicates")
        literal = object.__new__(logic.Lit)
        literal.__dict__ = {"_mln": mln, "_idx": None, "_negated": False, "_predname": predname, "_args": list(args)}
        literals.append(literal)
    conjunction = object.__new__(logic.Conjunction)
    conjunction.__dict__ = {"_mln": mln, "_idx": None, "_children": literals}
    return conjunction


def copy_formula(formula: Any, mln: MLN) -> Any:
    """Return ``formula.copy(mln=mln)``, without re-validating each literal where possible.

    Literals are not re-validated when the formula is made of literals and
    connectives (a query parsed once and used on many MLNs of the same
    predicates).
    """
    try:
        return clone(formula, mln, None, set())
    except Unsupported:
        return formula.copy(mln=mln, idx=None)


def with_formulas(
    template: MLN, formulas: Sequence[Any], weights: Sequence[float], domains: Mapping[str, Sequence[str]]
) -> MLN:
    """Return ``template`` (predicates, no formulas) with ``formulas`` at ``weights`` and ``domains``, materialised.

    The template's domains are replaced by ``domains`` (a superset of the
    formulas' constants): the result is what adding each formula with
    ``MLN.formula``, replacing the domains and ``materialize()`` give.

    Nothing is copied or parsed: the new MLN shares the template's logic and
    predicate objects, and each formula (made by :func:`conjunction_of_atoms`
    or another template-free formula) is *attached* to it -- its and its
    literals' ``mln`` and its ``idx`` set -- so one formula object serves the
    MLNs of many queries, one MLN at a time: the last made with it.
    Predicates no formula uses are left out, as ``materialize`` does.
    """
    mln = object.__new__(MLN)
    mln.__dict__ = dict(template.__dict__)
    used: set[str] = set()
    for i, formula in enumerate(formulas):
        _attach(formula, mln, i, used)
    mln._predicates = {name: pred for name, pred in template._predicates.items() if name in used}
    mln._formulas = list(formulas)
    mln._weights = list(weights)
    mln._fixweights = [False] * len(mln._formulas)
    mln._unique_templvars = [[] for _ in mln._formulas]
    mln.domains = {name: list(values) for name, values in template.domains.items()}
    mln.domains.update((name, list(values)) for name, values in domains.items())
    mln.domain_decls = list(template.domain_decls)
    mln.vars = dict(template.vars)
    mln._probreqs = list(template._probreqs)
    mln.fuzzypreds = list(template.fuzzypreds)
    mln._materialized = True
    return mln


def _attach(node: Any, mln: MLN, idx: int | None, used: set[str]) -> None:
    """Tie ``node`` and its sub-formulas to ``mln`` (``idx`` on the root).

    Its predicate names are collected into ``used``.
    """
    node._mln, node._idx = mln, idx
    if isinstance(node, (Logic.Lit, Logic.Equality)):
        if node._negated == 2 or any(arg[:1] == "+" for arg in node._args):
            raise ValueError(f"{node} is a formula template; with_formulas takes template-free formulas")
        if isinstance(node, Logic.Lit):
            used.add(node._predname)
    elif isinstance(node, _CONNECTIVES):
        for child in node._children:
            _attach(child, mln, None, used)
    else:
        raise ValueError(f"with_formulas takes literals and connectives, not {type(node).__name__}")
