"""queries: what a robot plan asks its memory (thesis 4.6, 6.3).

* :class:`RobotMemory` -- success probability, expected objects, general
  queries and designator completion on a memory written by memory_builder;
* :mod:`queries.answers` -- what it answers (:class:`Distribution`,
  :class:`SuccessEstimate`, :class:`Completion`), with the CLI's JSON;
* :func:`parse_designator` / :func:`to_cram` -- CRAM's designator notation;
* :func:`with_completed_designator` -- try completions until a plan succeeds.

Importing it does not import pracmln; opening a :class:`RobotMemory` does.
"""

from memory_builder.designator import Designator

from .answers import Completion, CompletionStep, Distribution, SuccessEstimate
from .completion import NoCompletionLeft, complete, with_completed_designator
from .notation import DesignatorSyntaxError, parse_designator, to_cram
from .robot_memory import Answer, QueryError, RobotMemory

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
