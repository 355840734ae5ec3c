"""From the normalised task tree to training databases, one per formula key (thesis 4.6 and 6.2).

The rules for designators of fewer than two properties are ours.

A goal-parameter designator with properties ``L`` (flattened, duplicates of
the same ``(key, value)`` removed -- two equal properties would let both
property variables bind to one object and break appendix A's condition 3):

* ``|L| >= 2``: one database per unordered pair of ``L`` (the thesis);
* ``|L| == 1``: one database pairing it with ``NO_PROPERTY``;
* ``|L| == 0``: one database with ``NO_PROPERTY`` and ``NO_OTHER_PROPERTY``.

A task without parameters contributes one database with the designator key
``NO_PARAMETER`` and the ``|L| == 0`` pair.  Every database so has exactly
one task, one designator and two properties, and every formula fixes all of
their atoms: appendix A's conditions 3-5 hold for all shapes alike (see
:mod:`memory_builder.weights`).

The task-less MLN counts the property pairs of every real designator (all
tasks); the parameterless placeholder carries no designator information and
is left out of it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import combinations
from typing import NamedTuple

from .designator import Designator
from .mln_design import (
    NO_FAILURE,
    NO_GOAL_PATTERN,
    NO_OTHER_PROPERTY,
    NO_PARAMETER,
    NO_PROPERTY,
    TaskFormula,
    TasklessFormula,
)
from .task_tree import Task, iter_tasks

#: The most flattened properties of one goal-parameter designator that is
#: learned: its pairs grow quadratically (64 properties: 2,016 pairs; docs/hardening.md).
MAX_DESIGNATOR_PROPERTIES = 64


def drop_oversized(roots: list[Task]) -> list[tuple[str, str, int]]:
    """Remove every goal parameter whose designator has too many properties, before any pair is made.

    Too many is more than :data:`MAX_DESIGNATOR_PROPERTIES` distinct flattened
    properties.  Returns (task, parameter, properties) of each removed.
    """
    dropped = []
    for task in iter_tasks(roots):
        kept = []
        for key, designator in task.parameters:
            size = len(set(designator.flatten())) if designator is not None else 0
            if size > MAX_DESIGNATOR_PROPERTIES:
                dropped.append((task.local_name, key, size))
            else:
                kept.append((key, designator))
        task.parameters = kept
    return dropped


def property_pairs(designator: Designator | None) -> list[TasklessFormula]:
    """Return the canonical property pairs of one designator (shapes above)."""
    flat = [] if designator is None else list(dict.fromkeys(designator.flatten()))
    if len(flat) == 0:
        flat = [NO_PROPERTY, NO_OTHER_PROPERTY]
    elif len(flat) == 1:
        flat.append(NO_PROPERTY)
    return [TasklessFormula(*sorted(pair)) for pair in combinations(flat, 2)]


#: One goal parameter's property pair, as a feature of a task (:mod:`calibration`).
Feature = tuple[str, TasklessFormula]


class Example(NamedTuple):
    """One task as an example for the calibrated weights (:mod:`calibration`).

    It holds its goal, its outcome and the (parameter key, property pair) of
    every formula it makes true, sorted (a pair twice if two parameters share
    key and pair).
    """

    name: str
    goal_pattern: str
    failure: str
    features: tuple[Feature, ...]


@dataclass
class EpisodeCounts:
    """What one episode adds to a memory (all additive).

    That is the formula-key counts of the task MLN and of the task-less MLN, and
    its tasks as examples.
    """

    task: Counter = field(default_factory=Counter)
    taskless: Counter = field(default_factory=Counter)
    examples: Counter = field(default_factory=Counter)

    def update(self, other: EpisodeCounts) -> EpisodeCounts:
        """Add ``other``'s counts to these (in place); returns self."""
        self.task.update(other.task)
        self.taskless.update(other.taskless)
        self.examples.update(other.examples)
        return self

    def __add__(self, other: EpisodeCounts) -> EpisodeCounts:
        """Return the counts of both in new counters.

        Adding is associative and commutative, so partial counts merge in any tree.
        """
        return EpisodeCounts().update(self).update(other)


def count_formulas(roots: list[Task]) -> EpisodeCounts:
    """Return the counts of one episode's (normalised, filtered) task tree."""
    counts = EpisodeCounts()
    for task in iter_tasks(roots):
        failure = task.failure or NO_FAILURE
        pattern = task.goal_pattern or NO_GOAL_PATTERN
        parameters: Sequence[tuple[str, Designator | None]] = task.parameters or [(NO_PARAMETER, None)]
        features: list[Feature] = []
        for key, designator in parameters:
            for pair in property_pairs(designator):
                counts.task[TaskFormula(task.name, failure, pattern, key, pair)] += 1
                features.append((key, pair))
                if designator is not None:
                    counts.taskless[pair] += 1
        counts.examples[Example(task.name, pattern, failure, tuple(sorted(features)))] += 1
    return counts


def counts_of_examples(examples: Counter) -> EpisodeCounts:
    """Return the counts that learning tasks with these examples adds, every parameter a designator.

    They are counted as :func:`count_formulas` counts them; for tests and
    benchmarks that make examples directly.
    """
    counts = EpisodeCounts(examples=Counter(examples))
    for e, n in examples.items():
        for key, pair in e.features:
            counts.task[TaskFormula(e.name, e.failure, e.goal_pattern, key, pair)] += n
            counts.taskless[pair] += n
    return counts
