"""Leaving out property objects no formula can use (docs/hardening.md).

A named designator property is three evidence atoms on its own property
object ``P``: ``designatorProperty(P,D)``, ``propertyKey(P,k)``,
``propertyValue(P,v)``.  If no formula of the memory has the property
``(k, v)``, every grounding of every formula with ``P`` for a property
variable needs ``P`` to have another key or value than the evidence gives it,
so it is false in every world; ``P``'s own atoms are fixed by the evidence.
Leaving ``P`` out of the evidence therefore changes no world's weight and no
probability -- provided ``k`` and ``v`` stay in their domains, since the
constants of the evidence are part of pracmln's domains (an open property may
take them).  They are kept as domain values of the evidence database.

pracmln grounds every atom over the domains, so a query naming n properties
has about 2 n^2 ground atoms; with this, only the properties the memory knows
count, and a designator with hundreds of unknown properties is answered as
fast as one with a few.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Container, Iterable

Literal = tuple[bool, str, list[str]]
KEY_DOMAIN, VALUE_DOMAIN = "designatorPropertyKey", "designatorPropertyValue"


def unused_properties(
    literals: Iterable[Literal], known: Container[tuple[str, str]]
) -> tuple[set[str], dict[str, list[str]]]:
    """Return the property objects to leave out (module docstring) and the domain constants to keep for them.

    The constants are the keys and values of the objects left out, which stay
    in the key and value domains.
    """
    literals = list(literals)
    uses: dict[str, list[Literal]] = defaultdict(list)
    for literal in literals:
        for argument in literal[2]:
            uses[argument].append(literal)
    unused: set[str] = set()
    domains: dict[str, list[str]] = {KEY_DOMAIN: [], VALUE_DOMAIN: []}
    for true, predname, args in literals:
        if not (true and predname == "propertyKey"):
            continue
        obj = args[0]
        own = {(pred, is_true, tuple(a)) for is_true, pred, a in uses[obj]}
        if len(own) != 3 or any(a[0] != obj or not is_true for _, is_true, a in own):
            continue
        by_pred = {pred: a for pred, _, a in own}
        if set(by_pred) != {"designatorProperty", "propertyKey", "propertyValue"}:
            continue
        key, value = by_pred["propertyKey"][1], by_pred["propertyValue"][1]
        if (key, value) not in known:
            unused.add(obj)
            domains[KEY_DOMAIN].append(key)
            domains[VALUE_DOMAIN].append(value)
    return unused, domains
