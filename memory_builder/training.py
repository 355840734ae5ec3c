"""From the normalised task tree to training databases, one per formula key
(thesis 4.6 and 6.2; issue 4 item 5 for the shapes beyond the thesis).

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
from itertools import combinations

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


def property_pairs(designator: Designator | None) -> list[TasklessFormula]:
    """The canonical property pairs of one designator (shapes above)."""
    flat = [] if designator is None else list(dict.fromkeys(designator.flatten()))
    if len(flat) == 0:
        flat = [NO_PROPERTY, NO_OTHER_PROPERTY]
    elif len(flat) == 1:
        flat.append(NO_PROPERTY)
    return [TasklessFormula(*sorted(pair)) for pair in combinations(flat, 2)]


def count_formulas(roots: list[Task]) -> tuple[Counter, Counter]:
    """Formula-key counts ``(task MLN, task-less MLN)`` of one episode."""
    task_counts: Counter = Counter()
    taskless_counts: Counter = Counter()
    for task in iter_tasks(roots):
        failure = task.failure or NO_FAILURE
        pattern = task.goal_pattern or NO_GOAL_PATTERN
        parameters: Sequence[tuple[str, Designator | None]] = task.parameters or [(NO_PARAMETER, None)]
        for key, designator in parameters:
            for pair in property_pairs(designator):
                task_counts[TaskFormula(task.name, failure, pattern, key, pair)] += 1
                if designator is not None:
                    taskless_counts[pair] += 1
    return task_counts, taskless_counts
