"""Which formulas a question can make true (docs/queries.md, "Cost").

pracmln grounds, and FastExact sums, every formula of an MLN; a lifelong
memory has tens of thousands.  The evidence of a question, however, fixes the
task's name and goal pattern, each designator's goal-parameter key and most
of its properties, so a formula of another task, pattern or key, or naming a
property that no property object of the designator can take, is false in
every world the evidence allows.  Such a formula changes no probability and
no count of compatible groundings -- provided its constants stay in the
domains, since pracmln's domains are the constants of all formulas and of the
evidence, and an open property may take any of them.  :class:`TaskIndex`
and :class:`TasklessIndex`, one per MLN of the memory, find the formulas
that can be true (a superset is harmless, a missing one would not be) and
the full domains; the answer on those is the answer on the
whole MLN (``tests/queries/test_formula_index.py`` checks it to 1e-9).

It reads the question itself (:class:`~queries.question.Question`): one task
with a name and a goal pattern (and perhaps its success), designators each
with a goal-parameter key, property objects each with a fixed or open key and
value and perhaps excluded keys.  A question with further evidence atoms -- a
general query's extra evidence -- gets ``None``: use the whole MLN.

    >>> from memory_builder.mln_design import TaskFormula, TasklessFormula
    >>> from queries.question import Question
    >>> f = TaskFormula("ACHIEVE", " ", "X", "?OBJ", TasklessFormula(("object.COLOR", "RED"), ("object.TYPE", "MUG")))
    >>> index = TaskIndex([f])
    >>> question = Question("ACHIEVE", "X").with_designator("?OBJ", [("object.TYPE", "MUG")]).with_open_property(0)
    >>> index.select(question) == [f]
    True
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence

from memory_builder.escaping import quote
from memory_builder.mln_design import NO_FAILURE, GoalFormula, Property, SingleFormula, TaskFormula, TasklessFormula

from .question import TASK, Literal, PropertyObject, Question

Formula = TaskFormula | SingleFormula | GoalFormula | TasklessFormula
#: what a group holds: the formulas that name properties
Named = TaskFormula | SingleFormula | TasklessFormula

#: The domains of the final design's constants, by predicate argument (listing 4.25).
TASK_DOMAINS = (
    "taskName",
    "failureName",
    "goalPattern",
    "goalParameter",
    "designatorPropertyKey",
    "designatorPropertyValue",
)
PROPERTY_DOMAINS = ("designatorPropertyKey", "designatorPropertyValue")


class _Group:
    """The formulas of one task, goal pattern and parameter key (or the task-less ones)."""

    __slots__ = ("formulas", "by_property", "by_pair", "singles")

    def __init__(self) -> None:
        self.formulas: list[Named] = []
        self.by_property: dict[Property, list[Named]] = defaultdict(list)
        #: the formulas of each (canonical) property pair, and the single-property
        #: formulas of the back-off weights (memory_builder.backoff) under their property
        self.by_pair: dict[TasklessFormula | Property, list[Named]] = defaultdict(list)
        self.singles: list[SingleFormula] = []

    def add(self, formula: TaskFormula | SingleFormula | TasklessFormula) -> None:
        self.formulas.append(formula)
        if isinstance(formula, SingleFormula):
            self.singles.append(formula)
            self.by_pair[formula.property].append(formula)
        else:
            self.by_pair[_pair_of(formula)].append(formula)
        for prop in set(_named(formula)):
            self.by_property[prop].append(formula)

    # what the selection reads of a group (queries.saved_index reads the same of a saved one)
    def every(self) -> Sequence[Named]:
        """Return every formula of the group."""
        return self.formulas

    def with_property(self, prop: Property) -> Sequence[Named]:
        """Return the formulas that name ``prop``."""
        return self.by_property.get(prop, ())

    def with_pair(self, key: TasklessFormula | Property) -> Sequence[Named]:
        """Return the formulas of a sorted property pair, or the single-property formulas of a property."""
        return self.by_pair.get(key, ())

    def single_formulas(self) -> Sequence[SingleFormula]:
        """Return the single-property formulas of the back-off weights."""
        return self.singles


def _pair_of(formula: TaskFormula | TasklessFormula) -> TasklessFormula:
    """Return a formula's property pair, sorted (as a question's pairs are looked up)."""
    pair = formula.properties if isinstance(formula, TaskFormula) else formula
    return TasklessFormula(*sorted(pair))


def _named(formula: TaskFormula | SingleFormula | TasklessFormula) -> tuple[Property, ...]:
    """Return the properties a formula names: two, or one for a single-property formula."""
    if isinstance(formula, SingleFormula):
        return (formula.property,)
    return formula.properties if isinstance(formula, TaskFormula) else formula


class _Task:
    """What the index reads of a question with a task: its goal and outcome, its designators' keys."""

    __slots__ = ("name", "goal_pattern", "failure", "by_designator")

    def __init__(self, question: Question) -> None:
        self.name, self.goal_pattern = question.task or "", question.goal_pattern or ""
        #: the one outcome the question allows, or None for any
        self.failure = NO_FAILURE if question.success else None
        #: (goal-parameter key, property objects) of each designator
        self.by_designator = [(d.key or "", list(d.properties)) for d in question.designators]


def _pair_fits(formula: TaskFormula | SingleFormula | TasklessFormula, objects: list[PropertyObject]) -> bool:
    """Distinct property objects can take the formula's properties."""
    if isinstance(formula, SingleFormula):
        return any(o.matches(formula.property) for o in objects)
    first, second = _named(formula)
    return any(a is not b and a.matches(first) and b.matches(second) for a in objects for b in objects)


def _candidates(group: _Group, objects: list[PropertyObject]) -> Sequence[Named]:
    """Return a superset of the group's formulas the objects can make true, without repeats."""
    named = [(o.key, o.value) for o in objects if o.key is not None and o.value is not None]
    open_objects = len(objects) - len(named)
    if open_objects >= 2:
        return group.every()
    if not open_objects:  # every pair the designator has, and its properties: looked up directly
        keys: list[TasklessFormula | Property] = [
            TasklessFormula(*sorted((a, b))) for i, a in enumerate(named) for b in named[i + 1 :] if a != b
        ]
        return [f for key in [*keys, *named] for f in group.with_pair(key)]
    found = {f: f for prop in named for f in group.with_property(prop)}
    # it may take the property of any single-property formula
    found.update((f, f) for f in group.single_formulas())
    return list(found.values())


def _only_narrows(question: Question, extra: Sequence[Literal]) -> bool:
    """Return whether the further evidence ``extra`` can only leave out worlds of the question's.

    It can when it names no object the question lacks (a new property object
    could take any property) and sets no atom the question sets (it could undo
    the question's evidence).  Then a formula false in every world of the
    question is false in every world with ``extra`` too, and the question's
    selection still holds every formula that can be true.
    """
    objects = {TASK} | {d.name for d in question.designators}
    objects |= {p.name for d in question.designators for p in d.properties}
    own = {(predicate, tuple(args)) for _, predicate, args in question.literals()}
    for _, predicate, args in extra:
        if (predicate, tuple(args)) in own:
            return False
        if any(arg not in objects and not arg.startswith('"') for arg in args):
            return False
    return True


class _Index:
    """What both indexes share: the properties and the domains of the MLN's constants."""

    def __init__(self, constants: dict[str, set[str]], properties: set[Property]) -> None:
        self._properties = frozenset(properties)
        self._constants = {
            **constants,
            "designatorPropertyKey": {key for key, _ in properties},
            "designatorPropertyValue": {value for _, value in properties},
        }
        self._domains: dict[str, list[str]] | None = None

    def properties(self) -> frozenset[Property]:
        """Every (key, value) some formula has (raw texts)."""
        return self._properties

    def knows(self, prop: Property) -> bool:
        """Return whether some formula has the property ``prop`` (raw texts)."""
        return prop in self._properties

    def keys(self) -> set[str]:
        """Return every property key some formula has."""
        return {key for key, _ in self._properties}

    def _full_domains(self) -> dict[str, list[str]]:
        """Return every constant of the MLN's formulas, quoted, by domain (computed once)."""
        if self._domains is None:
            self._domains = {name: sorted(quote(v) for v in values) for name, values in self._constants.items()}
        return self._domains

    def domains(
        self, question: Question | None = None, formulas: Iterable[Formula] | None = None
    ) -> dict[str, list[str]]:
        """Return every constant of the MLN's formulas, quoted, by domain.

        That is what pracmln's domains hold before the evidence adds its
        own.  Given the question and
        the formulas chosen for it, the property keys and values are only
        those of these formulas when every property object of the question has
        its key and value: then no atom can take another, and the answer is
        the same (a smaller domain only saves pracmln ground atoms that are
        false in every world).
        """
        full = self._full_domains()
        if question is None or formulas is None or question.extra:
            return full
        if any(not o.named for d in question.designators for o in d.properties):
            return full
        named = {p for f in formulas if not isinstance(f, GoalFormula) for p in _named(f)}
        return {
            **full,
            "designatorPropertyKey": sorted({quote(k) for k, _ in named}),
            "designatorPropertyValue": sorted({quote(v) for _, v in named}),
        }

    def select(self, question: Question, extra: Sequence[Literal] = ()) -> list[Formula] | None:
        """Return the formulas that can be true given the question's evidence, or None.

        None is for a question with evidence the index does not reason about:
        further atoms (:attr:`Question.extra`, ``extra`` as parsed) that could
        do more than fix more atoms of the question's own objects
        (:func:`_only_narrows`).
        """
        if question.extra and (len(extra) != len(question.extra) or not _only_narrows(question, extra)):
            return None  # atoms not given parsed, or that may do more than narrow
        found = self._candidates(question)
        if all(isinstance(f, GoalFormula) for f in found):
            # pracmln drops the predicates no formula uses: keep a formula with all of them that cannot be true
            witness = self._witness(question)
            return None if witness is None else [*found, witness]
        return list(dict.fromkeys(found))  # a formula once, even if two designators fit it

    def _candidates(self, question: Question) -> list[Formula]:
        raise NotImplementedError

    def _witness(self, question: Question) -> Formula | None:
        """Return a formula false in every world the question allows, if there is one."""
        raise NotImplementedError

    def groundings_without_experience(self, question: Question) -> int:
        """Count the compatible groundings the question allows whatever its designators' named properties are.

        These have no experience of those properties; there are none here.
        """
        return 0


class TaskIndex(_Index):
    """The task MLN's formulas by task, goal pattern and parameter key, and by property."""

    def __init__(self, formulas: Iterable[TaskFormula | SingleFormula | GoalFormula]) -> None:
        self.groups: dict[tuple[str, str], dict[str, _Group]] = defaultdict(lambda: defaultdict(_Group))
        #: the fitted weights' goal formulas (intercepts) by task and goal pattern
        self.goals: dict[tuple[str, str], list[GoalFormula]] = defaultdict(list)
        constants: dict[str, set[str]] = {name: set() for name in TASK_DOMAINS[:4]}
        properties: set[Property] = set()
        for f in formulas:
            for name, value in zip(TASK_DOMAINS[:3], (f.name, f.failure, f.goal_pattern)):
                constants[name].add(value)  # a goal formula's outcome may be in no other formula
            if isinstance(f, GoalFormula):
                self.goals[(f.name, f.goal_pattern)].append(f)
                continue
            self.groups[(f.name, f.goal_pattern)][f.parameter].add(f)
            constants[TASK_DOMAINS[3]].add(f.parameter)
            properties.update(_named(f))
        super().__init__(constants, properties)

    def _group(self, task: str, goal_pattern: str, parameter: str) -> _Group | None:
        """Return the formulas of a task, goal pattern and parameter key, if there are any."""
        return self.groups.get((task, goal_pattern), {}).get(parameter)

    def _goals(self, task: str, goal_pattern: str) -> Sequence[GoalFormula]:
        """Return the goal formulas (intercepts) of a task and goal pattern."""
        return self.goals.get((task, goal_pattern), ())

    def _candidates(self, question: Question) -> list[Formula]:
        task = _Task(question)
        found: list[Formula] = list(self._goal_formulas(task))
        for key, objects in task.by_designator:
            group = self._group(task.name, task.goal_pattern, key)
            if group is not None:
                found += [
                    f
                    for f in _candidates(group, objects)
                    if (task.failure is None or getattr(f, "failure", None) == task.failure) and _pair_fits(f, objects)
                ]
        return found

    def pairs_with(self, task: str, goal_pattern: str, parameter: str, prop: Property) -> list[TaskFormula]:
        """Return the task formulas of a task, goal pattern and parameter key whose pair has ``prop``."""
        group = self._group(task, goal_pattern, parameter)
        return [] if group is None else [f for f in group.with_property(prop) if isinstance(f, TaskFormula)]

    def _goal_formulas(self, task: _Task) -> list[GoalFormula]:
        return [f for f in self._goals(task.name, task.goal_pattern) if task.failure in (None, f.failure)]

    def groundings_without_experience(self, question: Question) -> int:
        """Count the compatible groundings the question allows whatever its designators' named properties are.

        These have no experience of those properties: one per goal formula the
        question leaves possible, and one per single-property formula an open
        property object could take (none for a question with evidence the index
        does not reason about).
        """
        if question.extra:
            return 0
        task = _Task(question)
        count = len(self._goal_formulas(task))
        for key, objects in task.by_designator:
            open_objects = [o for o in objects if not o.named]
            group = self._group(task.name, task.goal_pattern, key) if open_objects else None
            if group is None:
                continue
            count += sum(
                1
                for f in group.single_formulas()
                if task.failure in (None, f.failure)
                for o in open_objects
                if o.matches(f.property)
            )
        return count

    def _witness(self, question: Question) -> Formula | None:
        goal = (question.task, question.goal_pattern)
        for (name, pattern), groups in self.groups.items():
            if (name, pattern) != goal:
                return next(iter(groups.values())).formulas[0]
        return None  # every formula is of this task and pattern: rare; the whole MLN answers


class TasklessIndex(_Index):
    """The task-less MLN's property pairs, by property."""

    def __init__(self, pairs: Iterable[TasklessFormula]) -> None:
        self.group = _Group()
        properties: set[Property] = set()
        for pair in pairs:
            self.group.add(pair)
            properties.update(pair)
        super().__init__({}, properties)

    def _candidates(self, question: Question) -> list[Formula]:
        return [
            f
            for d in question.designators
            for f in _candidates(self.group, list(d.properties))
            if _pair_fits(f, list(d.properties))
        ]

    def _witness(self, question: Question) -> Formula | None:
        designators = [list(d.properties) for d in question.designators]
        return next((f for f in self.group.every() if not any(_pair_fits(f, o) for o in designators)), None)
