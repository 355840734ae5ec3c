"""Normalisation of the task tree (thesis section 6.2; log format §5.7-5.9)."""

from __future__ import annotations

import re

from .designator import Designator, Value
from .mln_design import HARD_CODED_POSE
from .task_tree import Task, iter_tasks

#: Log format §5.7 / thesis 6.2: contexts removed from the tree (compared case-insensitively).
DEFAULT_DROPPED_CONTEXTS: tuple[str, ...] = (
    "WITH-FAILURE-HANDLING",
    "WITH-DESIGNATORS",
    "PERFORM-ACTION-DESIGNATOR",
    "ANONYMOUS-TOP-LEVEL",
    "MOTION-PLANNING",
    "FIND-OBJECTS",
    "AT-LOCATION",
    "GOAL-MONITOR-ACTION",
    "GOAL-PERFORM",
)
#: "one digit, a dot, and a digit"; the log format leaves ``12.5``, ``-0.3``, ``1`` and ``2.0e-3`` alone
_ROUNDED = re.compile(r"[0-9]\.[0-9]+")


def dropped_contexts(
    keep_goal_perform: bool = False, contexts: tuple[str, ...] = DEFAULT_DROPPED_CONTEXTS
) -> frozenset[str]:
    """Return the contexts to drop; ``keep_goal_perform`` keeps GOAL-PERFORM (thesis table 7.4)."""
    chosen = {c.upper() for c in contexts}
    if keep_goal_perform:
        chosen.discard("GOAL-PERFORM")
    return frozenset(chosen)


def filter_tasks(roots: list[Task], dropped: frozenset[str], warnings: list[str] | None = None) -> list[Task]:
    """Log format §5.7: remove dropped tasks; their children take their place, in order.

    A removed task's designators and failure go with it; its annotated
    parameters move to its nearest kept ancestor (semrec logs them on the
    innermost context, often a ``WITH-FAILURE-HANDLING`` inside the plan they
    describe).  Annotations of a dropped root are lost, with a warning.
    """
    kept, lifted = _filter(roots, dropped)
    if lifted and warnings is not None:
        warnings.append(
            f"{len(lifted)} annotated parameter set(s) of dropped root tasks have no kept ancestor; not learned"
        )
    return kept


def _filter(tasks: list[Task], dropped: frozenset[str]) -> tuple[list[Task], list[Designator]]:
    """Return the kept tasks of one level, and the annotations their dropped tasks pass up."""
    kept: list[Task] = []
    lifted: list[Designator] = []
    for task in tasks:
        task.children, from_below = _filter(task.children, dropped)
        if task.context.upper() in dropped:
            kept.extend(task.children)
            lifted += task.annotations + from_below
        else:
            task.annotations += from_below
            kept.append(task)
    return kept, lifted


def normalise_text(text: str) -> str:
    """Log format §5.9: round ``d.d…`` texts to three decimals, then mark poses in the map frame.

    A pose in the map frame becomes the hard-coded pose marker.
    """
    if _ROUNDED.fullmatch(text):
        text = f"{float(text):.3f}"
    return HARD_CODED_POSE if text.startswith("(map,") else text


def normalise_designator(designator: Designator) -> Designator:
    """Log format §5.8 and §5.9, recursively."""
    properties: list[tuple[str, Value]] = []
    for key, value in designator.properties:
        if isinstance(value, Designator):
            properties.append((key, normalise_designator(value)))
        elif not (key == "PARAMETERS" and "\n" in value):
            properties.append((key, normalise_text(value)))
    return Designator(designator.kind, tuple(properties))


def normalise_values(roots: list[Task]) -> None:
    """Apply :func:`normalise_designator` to every goal parameter of the tree."""
    for task in iter_tasks(roots):
        task.parameters = [(key, normalise_designator(d)) for key, d in task.parameters]
