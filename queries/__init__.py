"""queries: what a robot plan asks its memory (thesis 4.6, 6.3).

* :class:`RobotMemory` -- success probability, expected objects, general
  queries and designator completion on a memory written by memory_builder;
* :mod:`queries.answers` -- what it answers (:class:`Distribution`,
  :class:`SuccessEstimate`, :class:`Completion`), with the CLI's JSON;
* :func:`parse_designator` / :func:`to_cram` -- CRAM's designator notation;
* :func:`with_completed_designator` -- try completions until a plan succeeds.

Inside: :mod:`~queries.question` (a question as a value, rendered as
evidence), :mod:`~queries.formula_index` (the formulas it can make true),
:mod:`~queries.saved_index` (the same, read from the generation's formulas.sqlite),
:mod:`~queries.reduction` (property objects no formula can use),
:mod:`~queries.completion` (section 6.3's backtracking),
:mod:`~queries.json_api`, :mod:`~queries.cli`, :mod:`~queries.live_memory`,
:mod:`~queries.service`, :mod:`~queries.http_server`, :mod:`~queries.workers` and
:mod:`~queries.client` (the command line and the HTTP service), :mod:`~queries.demo_memory`.

Importing it does not import pracmln; opening a :class:`RobotMemory` does
(and :class:`RobotMemory`, :class:`QueryError` and :class:`Answer` are
imported when first named).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from memory_builder.designator import Designator

from .answers import Completion, CompletionStep, Distribution, SuccessEstimate
from .completion import NoCompletionLeft, complete, with_completed_designator
from .notation import DesignatorSyntaxError, parse_designator, to_cram

if TYPE_CHECKING:
    from .robot_memory import Answer, QueryError, RobotMemory

#: imported on first use: the memory's modules cost a quarter second that the
#: command line's --help and the notation alone should not pay
_LAZY = frozenset({"Answer", "QueryError", "RobotMemory"})


def __getattr__(name: str) -> Any:
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from . import robot_memory

    value = getattr(robot_memory, name)
    globals()[name] = value
    return value


__all__ = [
    "Answer",
    "Completion",
    "CompletionStep",
    "Designator",
    "DesignatorSyntaxError",
    "Distribution",
    "NoCompletionLeft",
    "QueryError",
    "RobotMemory",
    "SuccessEstimate",
    "complete",
    "parse_designator",
    "to_cram",
    "with_completed_designator",
]
