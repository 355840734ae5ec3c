"""The task tree of one episode (log format §4, §5.1-5.3, §5.6).

Parent/child via ``subAction``, order via ``nextAction``, failures, goal
patterns and goal parameters joined from the designator documents by ID (§3).

Real logs come without (or with partial) designator dumps, so a designator
link whose document is missing, or has conflicting duplicates, is
*unresolved*: it contributes nothing and costs nothing else (log format Q1; issue
12).  What the OWL itself holds stands in where it can: the ``goalContext``
literal when no document gives a goal pattern (§5.2's optional deviation),
and the task's annotated parameters (:mod:`owl_reader`).  A task whose
``taskSuccess`` is false is never learned as a success (§4.5, open question
12): if §5.6 gave it no failure it gets its own ``eventFailure``'s, else
:data:`UNNAMED_FAILURE`.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from .designator import Designator
from .designator_reader import Pairs
from .documents import designator_kind, extract_designator, fold_parameters, goal_pattern
from .errors import LogError
from .owl_reader import ANNOTATION_LINK, OwlLog, RawTask

UNKNOWN_FAILURE = "UNKNOWN-FAILURE"
#: the failure of a task that says ``taskSuccess false`` but has no failure individual
UNNAMED_FAILURE = "UNNAMED-FAILURE"
#: Annotated parameters become one designator of this kind under this goal-parameter
#: key: the OWL property of the designators semrec logs them as (§5.3 keys a linked
#: designator by its property), whose IDs are ``object_…``.
ANNOTATION_KEY, ANNOTATION_KIND = ANNOTATION_LINK, "object"


@dataclass
class Task:
    """One plan context of the tree."""

    local_name: str
    context: str
    start: float | None = None
    end: float | None = None
    failure: str | None = None
    goal_pattern: str | None = None
    #: goal parameters ``(variable, designator)``, or ``(OWL property, designator)``
    #: for tasks without goal pattern (§5.3)
    parameters: list[tuple[str, Designator]] = field(default_factory=list)
    children: list[Task] = field(default_factory=list)
    designator_links: list[tuple[str, str]] = field(default_factory=list)
    #: the goal pattern of the ``goalContext`` literal (§5.2), used when no document gives one
    goal_context: str | None = None
    #: annotated parameters, one designator per task they were logged on
    #: (moved here from dropped tasks by :func:`normalise.filter_tasks`)
    annotations: list[Designator] = field(default_factory=list)

    @property
    def name(self) -> str:
        """Log format §5.1: the context with a leading ``GOAL-`` removed."""
        return self.context[5:] if self.context.startswith("GOAL-") else self.context


def iter_tasks(roots: list[Task]) -> Iterator[Task]:
    """All tasks, pre-order."""
    stack = list(reversed(roots))
    while stack:
        task = stack.pop()
        yield task
        stack.extend(reversed(task.children))


def _contains(parent: RawTask, child: RawTask) -> bool:
    if parent.start is None or parent.end is None or child.start is None:
        return False
    return parent.start <= child.start <= parent.end


def _parents(log: OwlLog) -> dict[str, str]:
    """Return each task's parent; raises on a cycle.

    Q7: a task with two parents keeps the one whose time span contains it, else
    the first in IRI order.
    """
    candidates: dict[str, list[str]] = {}
    for name, task in log.tasks.items():
        for child in sorted(set(task.sub_actions)):
            if child not in log.tasks:
                log.warnings.append(f"{log.path}: {name}: subAction target {child} is not a task; ignored")
            else:
                candidates.setdefault(child, []).append(name)
    parents = {}
    for child, names in candidates.items():
        names.sort()
        if len(names) > 1:
            fitting = [n for n in names if _contains(log.tasks[n], log.tasks[child])]
            log.warnings.append(f"{log.path}: {child}: subAction of several tasks {names} (Q7)")
            names = fitting or names
        parents[child] = names[0]
    cycle = find_cycle(parents)
    if cycle:
        raise LogError(log.path, f"task {cycle[0]}", f"subAction cycle {' -> '.join(cycle)}")
    return parents


def find_cycle(parents: Mapping[str, str]) -> list[str] | None:
    """Return the first cycle of a child -> parent map, its first node repeated at its end (``[a, b, a]``).

    None if there is none.

    >>> find_cycle({"a": "b", "b": "a", "c": "a"}), find_cycle({"a": "b"})
    (['a', 'b', 'a'], None)
    """
    done: set[str] = set()
    for start in sorted(parents):
        path: list[str] = []
        node = start
        while node in parents and node not in done:
            if node in path:
                return path[path.index(node) :] + [node]
            path.append(node)
            node = parents[node]
        done.update(path)
    return None


def _ordered(names: list[str], log: OwlLog, where: str) -> list[str]:
    """Log format §4.2: walk the nextAction chain, else order by start time and name."""
    members = set(names)
    heads = [n for n in names if not members.intersection(log.tasks[n].previous_actions)]
    if len(heads) == 1:
        chain: list[str] = []
        node: str | None = heads[0]
        while node is not None and node not in chain:
            chain.append(node)
            node = next((n for n in sorted(log.tasks[node].next_actions) if n in members), None)
        if node is None and len(chain) == len(members):
            return chain
    if len(names) > 1:
        log.warnings.append(f"{log.path}: {where}: nextAction chain broken; ordered by start time")
    return sorted(names, key=lambda n: (math.inf if log.tasks[n].start is None else log.tasks[n].start, n))


def _failure_name(log: OwlLog, failure: str) -> str:
    """Return the failure's label (Q8).

    A blank label names no failure: it is left
    out, and a failure with nothing but blank labels is :data:`UNKNOWN_FAILURE`,
    never the success marker ``" "``.
    """
    raw = log.failures.get(failure)
    labels = [label for label in raw.labels if label.strip()] if raw else []
    if raw and len(labels) < len(raw.labels):
        log.warnings.append(f"{log.path}: {failure}: blank failure label ignored")
        if not labels:
            return UNKNOWN_FAILURE
    if labels:
        if len(set(labels)) > 1:
            log.warnings.append(f"{log.path}: {failure}: merged failure with labels {labels} (Q8); using {labels[0]}")
        return labels[0]
    log.warnings.append(f"{log.path}: {failure}: failure without label (Q8)")
    return raw.classes[0] if raw and raw.classes else UNKNOWN_FAILURE


def _emitter(failure: str) -> str:
    return failure.split("_failure_", 1)[0]


def _attribute_failures(roots: list[Task], by_name: dict[str, Task], log: OwlLog, parents: dict[str, str]) -> None:
    """Log format §5.6 (thesis mode): attribute each failure to the tasks from its emitter to the topmost catcher.

    A failure goes to every task on the path from its emitter up to, excluding,
    the topmost catcher; uncaught failures to none.
    """
    post_order = list(reversed(list(iter_tasks(roots))))  # children before parents
    for task in post_order:
        raw = log.tasks[task.local_name]
        if not raw.event_failures:
            continue
        failure = raw.event_failures[0]
        label = _failure_name(log, failure)
        path: list[str] = []
        node: str | None = task.local_name
        while node is not None:
            path.append(node)
            node = parents.get(node)
        catchers = [
            i for i, n in enumerate(path) if any(_emitter(c) == _emitter(failure) for c in log.tasks[n].caught_failures)
        ]
        for name in path[: max(catchers, default=0)]:
            if by_name[name].failure is None:
                by_name[name].failure = label
    for task in post_order:  # §4.5: "false on the node that raised a failure"
        raw = log.tasks[task.local_name]
        if raw.success is False and task.failure is None:
            task.failure = _failure_name(log, raw.event_failures[0]) if raw.event_failures else UNNAMED_FAILURE


def context_pattern(goal_context: str | None) -> str | None:
    """§5.2 deviation: ``(OBJECT-IN-HAND ?OBJ)`` -> ``OBJECT-IN-HAND ?OBJ`` (the atoms, like a document's ``PATTERN``).

    None for no or an empty literal.
    """
    atoms = " ".join((goal_context or "").replace("(", " ").replace(")", " ").split())
    return atoms or None


def _annotation_designator(raw: RawTask) -> list[Designator]:
    return [Designator(ANNOTATION_KIND, tuple(raw.annotations))] if raw.annotations else []


def build_tree(log: OwlLog) -> list[Task]:
    """Build the ordered root tasks of an OWL log, with failures attributed."""
    parents = _parents(log)
    by_name = {
        n: Task(
            n,
            t.context,
            t.start,
            t.end,
            designator_links=list(t.designator_links),
            goal_context=context_pattern(t.goal_context),
            annotations=_annotation_designator(t),
        )
        for n, t in log.tasks.items()
    }
    children: dict[str, list[str]] = {}
    for child, parent in parents.items():
        children.setdefault(parent, []).append(child)
    for parent, names in children.items():
        by_name[parent].children = [by_name[n] for n in _ordered(sorted(names), log, parent)]
    roots = [by_name[n] for n in _ordered(sorted(set(log.tasks) - set(parents)), log, "roots")]
    _attribute_failures(roots, by_name, log, parents)
    return roots


NO_DOCUMENT = "no designator document"


@dataclass(frozen=True)
class Unresolved:
    """A designator link that contributes nothing: no document, or several different ones (log format Q1, Q2)."""

    task: str
    ident: str
    problem: str


def _document(index: dict[str, list[Pairs]], ident: str) -> tuple[Pairs | None, str]:
    """Return the one ``designator`` sub-document with this ID, or None and why (log format §3, Q1, Q2)."""
    docs = index.get(ident, [])
    if not docs:
        return None, NO_DOCUMENT
    bodies = [d["designator"] for d in docs]
    if any(body != bodies[0] for body in bodies[1:]):
        return None, f"{len(docs)} different documents with this ID (Q2)"
    return bodies[0], ""


def attach_designators(
    roots: list[Task], index: dict[str, list[Pairs]], path: str, warnings: list[str]
) -> list[Unresolved]:
    """Log format §5.2/5.3: give every task its goal pattern and goal parameters, then its annotated parameters.

    The goal pattern and parameters come from its linked designator documents
    (the ``goalContext`` pattern where none gives one), the annotated parameters
    go under :data:`ANNOTATION_KEY`.  Returns the links that could not be resolved.
    """
    unresolved: list[Unresolved] = []
    for task in iter_tasks(roots):
        linked = []
        for role, ident in task.designator_links:
            body, problem = _document(index, ident)
            if body is None:
                unresolved.append(Unresolved(task.local_name, ident, problem))
            else:
                linked.append((role, body))
        goals = [body for _, body in linked if isinstance(body.get("PATTERN"), Pairs)]
        where = f"{path}: {task.local_name}"
        if goals:
            patterns = sorted({goal_pattern(body["PATTERN"]) for body in goals})
            if len(patterns) > 1:
                warnings.append(f"{where}: several goal patterns {patterns}; using {patterns[0]}")
            goal = next(b for b in goals if goal_pattern(b["PATTERN"]) == patterns[0])
            task.goal_pattern = patterns[0]
            parameters = goal.get("PARAMETERS")
            if isinstance(parameters, Pairs):
                for key, value in fold_parameters(parameters).pairs:
                    if isinstance(value, Pairs) and designator_kind(value) is not None:
                        task.parameters.append((key, extract_designator(value, warnings, f"{where}/{key}")))
        else:
            task.goal_pattern = task.goal_context
            for role, body in linked:
                if body.values_of("_designator_type"):
                    task.parameters.append((role, extract_designator(body, warnings, f"{where}/{role}")))
        task.parameters += [(ANNOTATION_KEY, designator) for designator in task.annotations]
    return unresolved
