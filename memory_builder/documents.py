"""From a designator document to :class:`Designator` values (log format §2.4, §2.5, §5.2, §5.4 and §5.5).

Goal pattern strings, folding of empty-key ``PARAMETERS`` and designator
extraction.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from .designator import KINDS, MAX_DEPTH, Designator
from .designator_reader import Pairs


def goal_pattern(pattern: Pairs) -> str:
    """All atoms of a ``PATTERN`` list, depth-first, joined by single spaces (§2.5)."""
    atoms: list[str] = []

    def walk(value: Any) -> None:
        if isinstance(value, Pairs):
            for _, item in value.pairs:
                walk(item)
        elif isinstance(value, list):
            for item in value:
                walk(item)
        elif value is not None:
            atoms.append(scalar_text(value))

    walk(pattern)
    return " ".join(atoms)


def _is_pair_document(doc: Pairs) -> bool:
    return len(doc.pairs) == 2 and all(k == "" for k, _ in doc.pairs) and isinstance(doc.pairs[0][1], str)


def fold_parameters(doc: Pairs) -> Pairs:
    """Log format §5.4: replace empty-key pair documents by keyed entries, bottom-up.

    The fold descends only through ``""`` fields; keyed input passes unchanged.
    """
    out: list[tuple[str, Any]] = []
    for key, value in doc.pairs:
        if key == "" and isinstance(value, Pairs):
            value = fold_parameters(value)
            if _is_pair_document(value):
                out.append((value.pairs[0][1], value.pairs[1][1]))
                continue
        out.append((key, value))
    return Pairs(out)


def designator_kind(doc: Pairs) -> str | None:
    """Return the type of a (folded) sub-document if it is a designator (§5.5, Q13)."""
    for field in ("_designator_type", "_DESIGNATOR_TYPE"):
        values = doc.values_of(field)
        if len(values) == 1 and isinstance(values[0], str):
            kind = values[0].lower()
            return kind if kind in KINDS else "unknown"
    return None


def scalar_text(value: Any) -> str:
    """Return a scalar as text: strings as is, doubles as they print, booleans as ``T``/``NIL`` (§5.5, Q12)."""
    if isinstance(value, bool):
        return "T" if value else "NIL"
    if isinstance(value, datetime):
        return value.isoformat()
    return value if isinstance(value, str) else str(value)


def _numbers(doc: Any, names: str) -> list[float] | None:
    if not isinstance(doc, Pairs) or sorted(doc.keys()) != sorted(names):
        return None
    numbers: list[float] = []
    for n in names:
        v = doc.get(n)
        if not isinstance(v, (int, float)) or isinstance(v, bool):
            return None
        numbers.append(float(v))
    return numbers


def pose_text(doc: Pairs) -> str | None:
    """Return ``(x,y,z,w,qx,qy,qz)`` for a pose, ``(frame,x,...)`` for a pose stamped, else None.

    As §5.5 has them: w first, three decimals.
    """
    keys = sorted(doc.keys())
    if keys == ["orientation", "position"]:
        position, orientation = _numbers(doc["position"], "xyz"), _numbers(doc["orientation"], "wxyz")
        if position is None or orientation is None:
            return None
        return "(" + ",".join(f"{n:.3f}" for n in position + orientation) + ")"
    if keys == ["header", "pose"] and isinstance(doc["header"], Pairs) and isinstance(doc["pose"], Pairs):
        frame, pose = doc["header"].get("frame_id"), pose_text(doc["pose"])
        if isinstance(frame, str) and pose is not None:
            return f"({frame},{pose[1:]}"
    return None


def extract_designator(doc: Pairs, warnings: list[str], where: str, depth: int = 1) -> Designator:
    """Log format §5.5: build a designator from a (folded) document that is one.

    Designators nested deeper than :data:`MAX_DEPTH` are dropped with a warning.
    """
    kind = designator_kind(doc) or "unknown"
    properties: list[tuple[str, Any]] = []
    for key, value in doc.pairs:
        if key.startswith("_") or value is None:
            continue
        if isinstance(value, Pairs):
            if designator_kind(value) is not None:
                if depth >= MAX_DEPTH:
                    warnings.append(
                        f"{where}: property {key!r} nests designators deeper than {MAX_DEPTH} levels; ignored"
                    )
                    continue
                properties.append((key, extract_designator(value, warnings, f"{where}/{key}", depth + 1)))
            elif (pose := pose_text(value)) is not None:
                properties.append((key, pose))
            else:
                warnings.append(f"{where}: property {key!r} is a list or empty document; ignored")
        elif isinstance(value, list):
            warnings.append(f"{where}: property {key!r} is an array; ignored (Q12)")
        else:
            properties.append((key, scalar_text(value)))
    return Designator(kind, tuple(properties))
