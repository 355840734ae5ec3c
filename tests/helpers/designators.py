"""Object designators in CRAM notation, as the query tests write them."""

from __future__ import annotations


def obj(kind: str, on: str | None = None, name: str | None = None, extra: str = "") -> str:
    """``(an object (type KIND)EXTRA (at (a location (on "ON") (name "NAME"))))``;
    ``on`` and ``name`` are left out where not given, the whole ``at`` without
    either; ``extra`` (CRAM text, with its leading space) comes before the ``at``.

    >>> obj("mug", "Cupboard", "cupboard_1", extra=' (distance "near")')
    '(an object (type mug) (distance "near") (at (a location (on "Cupboard") (name "cupboard_1"))))'
    """
    location = "".join(f' ({key} "{value}")' for key, value in (("on", on), ("name", name)) if value)
    at = f" (at (a location{location}))" if location else ""
    return f"(an object (type {kind}){extra}{at})"
