"""The schema of ``memory.json`` (docs/hardening.md).

A damaged or hand-edited ``memory.json`` must give one clear error naming the
field, never a traceback or a memory that silently counts wrong: every count
is a positive integer (floats and booleans are not), the constant is finite,
positive and at most :data:`~memory_builder.weights.MAX_CONSTANT`, every
formula row has its eight texts and its count, every episode its fields.
The schema (JSON Schema draft 7) is checked by ``fastjsonschema``, which
compiles it to Python: a memory of 100,000 formulas is validated in about
50 ms (a generic validator took 5 s).  Integral floats (JSON ``1.0``), which
draft 7 counts as integers, are refused in counts afterwards; ``NaN`` and
``Infinity`` are refused when the JSON is parsed.

    >>> validate({"format": "robot-memory"}, "memory.json")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    memory_builder.errors.MemoryFormatError: memory.json: field $: must contain ['constant', ...] properties
"""

from __future__ import annotations

import json
from collections.abc import Callable, Hashable, Sequence, Sized
from typing import Any

import fastjsonschema

from .errors import MemoryFormatError
from .weights import MAX_CONSTANT

_COUNT = {"type": "integer", "minimum": 1}
_SIZE = {"type": "integer", "minimum": 0}
_TEXT = {"type": "string"}
#: one feature of a task example: parameter key and two (key, value) properties
_FEATURE = {"type": "array", "items": _TEXT, "minItems": 5, "maxItems": 5}
#: the weight modes (memory_builder.memory.WEIGHT_MODES; kept here, which memory imports)
WEIGHT_MODES = ("closed-form", "calibrated", "backoff")
#: sigma^2 of the calibrated weights' Gaussian prior on each parameter unless a
#: memory names its own (docs/calibrated-weights.md; memory_builder.calibration)
DEFAULT_PRIOR_VARIANCE = 1.0


def _row(texts: int) -> dict:
    return {"type": "array", "items": [_TEXT] * texts + [_COUNT], "minItems": texts + 1, "maxItems": texts + 1}


def _parameters(texts: int) -> dict:
    """Rows of ``texts`` texts and a fitted number."""
    return {
        "type": "array",
        "items": {
            "type": "array",
            "items": [_TEXT] * texts + [{"type": "number"}],
            "minItems": texts + 1,
            "maxItems": texts + 1,
        },
    }


SCHEMA: dict[str, Any] = {
    "$schema": "http://json-schema.org/draft-07/schema#",
    "type": "object",
    "required": [
        "format",
        "version",
        "constant",
        "constant_user_set",
        "dropped_contexts",
        "episodes",
        "task_formulas",
        "taskless_formulas",
    ],
    "properties": {
        "format": {"const": "robot-memory"},
        "version": {"const": 1},
        "constant": {"type": "number", "exclusiveMinimum": 0, "maximum": MAX_CONSTANT},
        "constant_user_set": {"type": "boolean"},
        "dropped_contexts": {"type": "array", "items": _TEXT},
        "episodes": {
            "type": "array",
            "items": {
                "type": "object",
                "required": ["hash", "source", "tasks", "designators", "databases", "warnings"],
                "properties": {
                    "hash": {"type": "string", "minLength": 1},
                    "source": _TEXT,
                    "tasks": _SIZE,
                    "designators": _SIZE,
                    "databases": _SIZE,
                    "warnings": _SIZE,
                    "unresolved": _SIZE,
                    "run": {"type": "string", "pattern": "^([0-9a-f]{64})?$"},
                },
                "additionalProperties": False,
            },
        },
        "task_formulas": {"type": "array", "items": _row(8)},
        "task_examples": {
            "type": "array",
            "items": {
                "type": "array",
                "items": [_TEXT, _TEXT, _TEXT, {"type": "array", "items": _FEATURE, "minItems": 1}, _COUNT],
                "minItems": 5,
                "maxItems": 5,
            },
        },
        "weights": {"enum": list(WEIGHT_MODES)},
        "prior_variance": {"type": "number", "exclusiveMinimum": 0},
        "calibration": {
            "type": "array",
            "items": {"type": "array", "items": [_TEXT] * 8 + [{"type": "number"}], "minItems": 9, "maxItems": 9},
        },
        "calibration_goals": {
            "type": "array",
            "items": {"type": "array", "items": [_TEXT] * 3 + [{"type": "number"}], "minItems": 4, "maxItems": 4},
        },
        "bins": {
            "type": "array",
            "items": {
                "type": "array",
                "items": [_TEXT, {"type": "array", "items": {"type": "number"}}],
                "minItems": 2,
                "maxItems": 2,
            },
        },
        "backoff_pairs": _parameters(8),
        "backoff_singles": _parameters(6),
        "backoff_goals": _parameters(3),
        "backoff_variances": {
            "type": "array",
            "items": {
                "type": "array",
                "items": [
                    _TEXT,
                    _TEXT,
                    {"enum": ["single", "pair"]},
                    _TEXT,
                    {"type": "array", "items": _TEXT, "minItems": 1, "maxItems": 2},
                    {"type": "number", "exclusiveMinimum": 0},
                ],
                "minItems": 6,
                "maxItems": 6,
            },
        },
        "taskless_formulas": {"type": "array", "items": _row(4)},
        "files": {"type": "object", "additionalProperties": {"type": "string", "pattern": "^[0-9a-f]{64}$"}},
        "stats": {"type": "object"},
    },
}
VALIDATOR = fastjsonschema.compile(SCHEMA)
#: where counts and sizes are, for the check that they are not integral floats
_INTEGERS = (("task_formulas", (8,)), ("taskless_formulas", (4,)), ("task_examples", (4,)))
_EPISODE_SIZES = ("tasks", "designators", "databases", "warnings", "unresolved")


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a number a memory can hold")


def loads(text: str, where: str) -> dict:
    """Parse ``memory.json`` text: :class:`MemoryFormatError` for bad JSON (and ``NaN``/``Infinity``)."""
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except ValueError as exc:
        raise MemoryFormatError(f"{where}: not readable JSON ({exc})") from exc


def validate(data: Any, where: str) -> None:
    """Raise :class:`MemoryFormatError` naming the first bad field of ``data``.

    Its rows' uniqueness is :func:`refuse_duplicates`'s, checked on the keys
    the reader builds anyway.
    """
    try:
        VALIDATOR(data)
    except fastjsonschema.JsonSchemaValueException as exc:
        name = "$" + (exc.name or "data")[len("data") :]
        message = (
            exc.message[len(exc.name or "") :].strip() if exc.message.startswith(exc.name or "\0") else exc.message
        )
        raise MemoryFormatError(f"{where}: field {name}: {message}") from None
    for field, positions in _INTEGERS:
        for i, row in enumerate(data.get(field, ())):
            for position in positions:
                if type(row[position]) is not int:
                    raise MemoryFormatError(
                        f"{where}: field $.{field}[{i}][{position}]: must be an integer, not {row[position]!r}"
                    )
    for i, episode in enumerate(data["episodes"]):
        for size in _EPISODE_SIZES:
            if size in episode and type(episode[size]) is not int:
                raise MemoryFormatError(f"{where}: field $.episodes[{i}].{size}: must be an integer")


def refuse_duplicates(where: str, field: str, rows: Sequence, keyed: Sized, key: Callable[[Any], Hashable]) -> None:
    """Raise :class:`MemoryFormatError` naming the first row of ``field`` that repeats an earlier one.

    It is raised if ``keyed`` (the rows keyed by ``key``, as the reader stores
    them) holds fewer entries than ``rows``: a repeated row would silently
    count once.
    """
    if len(keyed) == len(rows):
        return
    seen = set()
    for i, row in enumerate(rows):
        k = key(row)
        if k in seen:
            raise MemoryFormatError(f"{where}: field $.{field}[{i}]: a duplicate of an earlier entry")
        seen.add(k)
