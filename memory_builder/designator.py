"""Designators: CRAM's nested key/value descriptions, as an immutable value.

A designator has a *kind* (``object``, ``location``, ``action``, ``human`` or
``unknown``) and an ordered tuple of properties; a property's value is either
a text or another designator.  Keys are kept as CRAM writes them in logs
(upper case, e.g. ``TYPE``, ``AT``, ``ON``).

:meth:`Designator.flatten` implements the key flattening of thesis section
4.6 (and log format §5.10): nested designators are merged
into one, the path to each property is encoded in its key (a key's own ``:``
and ``%`` are percent-encoded, :func:`flat_key`), e.g.::

    >>> mug = Designator("object", (("TYPE", "MUG"),
    ...     ("AT", Designator("location", (("ON", "Cupboard"),
    ...                                    ("NAME", "kitchen_sink_block"))))))
    >>> mug.flatten()
    (('object.TYPE', 'MUG'), ('object.AT::location.ON', 'Cupboard'), ('object.AT::location.NAME', 'kitchen_sink_block'))
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Union

KINDS = ("object", "location", "action", "human", "unknown")
#: How deep designators may nest (a location of an object is depth 2); deeper
#: ones are refused by the readers and the query notation (docs/hardening.md).
MAX_DEPTH = 32

Value = Union[str, "Designator"]
_ENCODED = re.compile("%(25|3A)")


def flat_key(key: str) -> str:
    """Return a key as it appears in a flattened key: ``%`` and ``:`` percent-encoded.

    So ``::`` only ever separates nested designators (CRAM's keys, upper
    case letters, digits and ``-``, are unchanged).
    """
    return key.replace("%", "%25").replace(":", "%3A")


def unflat_key(text: str) -> str:
    """Inverse of :func:`flat_key`."""
    return _ENCODED.sub(lambda m: "%" if m.group(1) == "25" else ":", text)


@dataclass(frozen=True)
class Designator:
    """An immutable designator: ``kind`` plus ordered ``(key, value)`` pairs."""

    kind: str
    properties: tuple[tuple[str, Value], ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        """Check the kind and that every value is a str or a Designator; store the properties as a tuple."""
        if self.kind not in KINDS:
            raise ValueError(f"unknown designator kind {self.kind!r}; expected one of {KINDS}")
        props = tuple((str(k), v) for k, v in self.properties)
        for key, value in props:
            if not isinstance(value, (str, Designator)):
                raise TypeError(f"property {key!r}: value must be str or Designator, not {type(value).__name__}")
        object.__setattr__(self, "properties", props)

    def get(self, key: str, default: Value | None = None) -> Value | None:
        """Return the first value stored under ``key`` (keys may repeat)."""
        for k, v in self.properties:
            if k == key:
                return v
        return default

    def keys(self) -> list[str]:
        """Return the keys of the properties, in order (a repeated key as often as it occurs)."""
        return [k for k, _ in self.properties]

    def depth(self) -> int:
        """1 for a designator without nested designators, else one more than its deepest."""
        return 1 + max((v.depth() for _, v in self.properties if isinstance(v, Designator)), default=0)

    def with_property(self, key: str, value: Value) -> Designator:
        """Return a copy with ``(key, value)`` appended."""
        return Designator(self.kind, self.properties + ((key, value),))

    def iter_flat(self, prefix: str = "") -> Iterator[tuple[str, str]]:
        """Yield the ``(flattened key, text value)`` of every property, descending into nested designators."""
        head = f"{prefix}::{self.kind}." if prefix else f"{self.kind}."
        for key, value in self.properties:
            if isinstance(value, Designator):
                yield from value.iter_flat(head + flat_key(key))
            else:
                yield head + flat_key(key), value

    def flatten(self) -> tuple[tuple[str, str], ...]:
        """All leaf properties as ``(flattened key, text)`` pairs, in order."""
        return tuple(self.iter_flat())

    @classmethod
    def from_flat(cls, pairs: list[tuple[str, str]] | tuple[tuple[str, str], ...]) -> Designator:
        """Rebuild a designator from flattened pairs (inverse of :meth:`flatten`).

        Nested designators are merged by path, so the result has one
        sub-designator per distinct path prefix, in first-seen order.
        """
        if not pairs:
            raise ValueError("cannot rebuild a designator from no properties")
        kinds = {key.split("::", 1)[0].split(".", 1)[0] for key, _ in pairs}
        if len(kinds) != 1:
            raise ValueError(f"flattened keys disagree on the designator kind: {sorted(kinds)}")
        kind = kinds.pop()
        groups: dict[str, list[tuple[str, str]]] = {}
        order: list[tuple[str, str | list[tuple[str, str]]]] = []
        for key, value in pairs:
            head, dot, rest = key.partition(".")
            if head != kind or not dot:
                raise ValueError(f"malformed flattened key {key!r}")
            prop, sep, sub = rest.partition("::")
            prop = unflat_key(prop)
            if sep:
                if prop not in groups:
                    groups[prop] = []
                    order.append((prop, groups[prop]))
                groups[prop].append((sub, value))
            else:
                order.append((prop, value))
        props = tuple((k, cls.from_flat(v) if isinstance(v, list) else v) for k, v in order)
        return cls(kind, props)
