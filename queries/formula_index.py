"""Which formulas a question can make true (docs/queries.md, "Cost").

pracmln grounds, and FastExact sums, every formula of an MLN; a lifelong
memory has tens of thousands.  The evidence of a question, however, fixes the
task's name and goal pattern, each designator's goal-parameter key and most
of its properties, so a formula of another task, pattern or key, or naming a
property that no property object of the designator can take, is false in
every world the evidence allows.  Such a formula changes no probability and
no count of compatible groundings -- provided its constants stay in the
domains, since pracmln's domains are the constants of all formulas and of the
evidence, and an open property may take any of them.  :class:`FormulaIndex`
finds the formulas that can be true (a superset is harmless, a missing one
would not be) and the full domains; the answer on those is the answer on the
whole MLN (``tests/queries/test_formula_index.py`` checks it to 1e-9).

The evidence it understands is what :mod:`queries.evidence` writes: one task
with a name and a goal pattern (and perhaps a failure), designators each with
a goal-parameter key, property objects each of one designator with a fixed,
open or excluded key and a fixed or open value.  Anything else -- a general
query's extra evidence, say -- gets ``None``: use the whole MLN.

    >>> from memory_builder.mln_design import TaskFormula, TasklessFormula
    >>> f = TaskFormula("ACHIEVE", " ", "X", "?OBJ", TasklessFormula(("object.COLOR", "RED"), ("object.TYPE", "MUG")))
    >>> index = FormulaIndex([f], [])
    >>> literals = [(True, "name", ["Task", '"ACHIEVE"']), (True, "goalPattern", ["Task", '"X"']),
    ...             (True, "goalParameter", ["D", "Task"]), (True, "goalParameterKey", ["D", '"?OBJ"']),
    ...             (True, "designatorProperty", ["P", "D"]), (True, "propertyKey", ["P", '"object.TYPE"']),
    ...             (True, "propertyValue", ["P", '"MUG"']), (True, "designatorProperty", ["O", "D"])]
    >>> index.select(literals, taskless=False) == [f]
    True
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field

from memory_builder.escaping import quote, unquote
from memory_builder.mln_design import GoalFormula, Property, SingleFormula, TaskFormula, TasklessFormula

Literal = tuple[bool, str, list[str]]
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


def _pair_of(formula: TaskFormula | TasklessFormula) -> TasklessFormula:
    """A formula's property pair, sorted (as a question's pairs are looked up)."""
    pair = formula.properties if isinstance(formula, TaskFormula) else formula
    return TasklessFormula(*sorted(pair))


def _named(formula: TaskFormula | SingleFormula | TasklessFormula) -> tuple[Property, ...]:
    """The properties a formula names: two, or one for a single-property formula."""
    if isinstance(formula, SingleFormula):
        return (formula.property,)
    return formula.properties if isinstance(formula, TaskFormula) else formula


@dataclass
class _PropertyObject:
    """What the evidence says of one property object (raw texts, None: open)."""

    designator: str
    key: str | None = None
    value: str | None = None
    excluded: set[str] = field(default_factory=set)

    def matches(self, prop: Property) -> bool:
        key, value = prop
        return self.key in (None, key) and key not in self.excluded and self.value in (None, value)


class _Unknown(Exception):
    """Evidence of a shape the index does not reason about."""


def _text(constant: str) -> str:
    try:
        return unquote(constant)
    except ValueError:
        raise _Unknown from None


def _set_once(record: dict, field_name: str, value: str) -> None:
    if record.setdefault(field_name, value) != value:
        raise _Unknown


def _task_literal(predname: str, a: str, b: str, task: dict[str, str], task_objects: set[str], keys: dict) -> None:
    """One true literal about the task or its goal parameters (else _Unknown)."""
    if predname in ("name", "goalPattern", "failure"):
        task_objects.add(a)
        _set_once(task, predname, _text(b))
    elif predname == "goalParameter":
        task_objects.add(b)
        keys.setdefault(a, "")
    elif predname == "goalParameterKey":
        if keys.get(a) not in (None, "", _text(b)):
            raise _Unknown
        keys[a] = _text(b)
    else:
        raise _Unknown


def _property_objects(attached: dict[str, str], facts: list[tuple[str, str, str, bool]]) -> dict[str, _PropertyObject]:
    """The property objects of the designators, with what the evidence says of their key and value."""
    objects = {obj: _PropertyObject(designator) for obj, designator in attached.items()}
    for predname, obj, text, true in facts:
        if obj not in objects:
            raise _Unknown  # a property object of no designator
        record = objects[obj]
        if predname == "propertyKey" and not true:
            record.excluded.add(text)
            continue
        if not true:
            raise _Unknown
        field_name = "key" if predname == "propertyKey" else "value"
        if getattr(record, field_name) not in (None, text):
            raise _Unknown
        setattr(record, field_name, text)
    return objects


def _analyse(literals: Iterable[Literal], taskless: bool):
    """(task fields, designator keys, property objects by designator) or _Unknown."""
    task: dict[str, str] = {}
    task_objects: set[str] = set()
    keys: dict[str, str] = {}
    attached: dict[str, str] = {}
    facts: list[tuple[str, str, str, bool]] = []
    for true, predname, args in literals:
        if len(args) != 2:
            raise _Unknown
        a, b = args
        if predname == "designatorProperty" and true:
            if attached.setdefault(a, b) != b:
                raise _Unknown
        elif predname in ("propertyKey", "propertyValue"):
            facts.append((predname, a, _text(b), true))
        elif taskless or not true:
            raise _Unknown
        else:
            _task_literal(predname, a, b, task, task_objects, keys)
    if not taskless and (
        len(task_objects) != 1
        or "name" not in task
        or "goalPattern" not in task
        or any(key == "" for key in keys.values())
    ):
        raise _Unknown
    by_designator: dict[str, list[_PropertyObject]] = defaultdict(list)
    for record in _property_objects(attached, facts).values():
        by_designator[record.designator].append(record)
    if not taskless and not set(by_designator) <= set(keys):
        raise _Unknown
    return task, keys, by_designator


def _pair_fits(formula: TaskFormula | SingleFormula | TasklessFormula, objects: list[_PropertyObject]) -> bool:
    """Distinct property objects can take the formula's properties."""
    if isinstance(formula, SingleFormula):
        return any(o.matches(formula.property) for o in objects)
    first, second = _named(formula)
    return any(a is not b and a.matches(first) and b.matches(second) for a in objects for b in objects)


def _candidates(group: _Group, objects: list[_PropertyObject]) -> list[Named]:
    """A superset of the group's formulas the objects can make true, without repeats."""
    named = [(o.key, o.value) for o in objects if o.key is not None and o.value is not None]
    open_objects = len(objects) - len(named)
    if open_objects >= 2:
        return group.formulas
    if not open_objects:  # every pair the designator has, and its properties: looked up directly
        keys: list[TasklessFormula | Property] = [
            TasklessFormula(*sorted((a, b))) for i, a in enumerate(named) for b in named[i + 1 :] if a != b
        ]
        return [f for key in [*keys, *named] for f in group.by_pair.get(key, ())]
    found = {id(f): f for prop in named for f in group.by_property.get(prop, ())}
    if open_objects:  # it may take the property of any single-property formula
        found.update((id(f), f) for f in group.singles)
    return list(found.values())


class FormulaIndex:
    """The formulas of a memory by task, goal pattern and parameter key, and
    by property; the domains of their constants (module docstring)."""

    def __init__(
        self, task_formulas: Iterable[TaskFormula | GoalFormula], taskless_formulas: Iterable[TasklessFormula]
    ):
        self.groups: dict[tuple[str, str], dict[str, _Group]] = defaultdict(lambda: defaultdict(_Group))
        #: the calibrated weights' goal formulas (intercepts) by task and goal pattern
        self.goals: dict[tuple[str, str], list[GoalFormula]] = defaultdict(list)
        constants: dict[str, set[str]] = {name: set() for name in TASK_DOMAINS[:4]}
        properties: set[Property] = set()
        for f in task_formulas:
            if isinstance(f, GoalFormula):
                self.goals[(f.name, f.goal_pattern)].append(f)
                continue
            self.groups[(f.name, f.goal_pattern)][f.parameter].add(f)
            for name, value in zip(TASK_DOMAINS[:4], (f.name, f.failure, f.goal_pattern, f.parameter)):
                constants[name].add(value)
            properties.update(_named(f))
        self.taskless = _Group()
        taskless_properties: set[Property] = set()
        for pair in taskless_formulas:
            self.taskless.add(pair)
            taskless_properties.update(pair)
        self._properties = {False: frozenset(properties), True: frozenset(taskless_properties)}
        taskless_constants: dict[str, set[str]] = {}
        for found, pairs in ((constants, properties), (taskless_constants, taskless_properties)):
            found["designatorPropertyKey"] = {key for key, _ in pairs}
            found["designatorPropertyValue"] = {value for _, value in pairs}
        self._constants = {False: constants, True: taskless_constants}
        self._domains: dict[bool, dict[str, list[str]]] = {}

    def properties(self, taskless: bool) -> frozenset[Property]:
        """Every (key, value) some formula has (raw texts)."""
        return self._properties[taskless]

    def domains(
        self, taskless: bool, literals: Iterable[Literal] | None = None, formulas: Iterable[Formula] | None = None
    ) -> dict[str, list[str]]:
        """Every constant of the MLN's formulas, quoted, by domain: what pracmln's
        domains hold before the evidence adds its own.  Given the evidence and
        the formulas chosen for it, the property keys and values are only
        those of these formulas when every property object of the evidence has
        its key and value: then no atom can take another, and the answer is
        the same (a smaller domain only saves pracmln ground atoms that are
        false in every world)."""
        if taskless not in self._domains:
            self._domains[taskless] = {
                name: sorted(quote(v) for v in values) for name, values in self._constants[taskless].items()
            }
        full = self._domains[taskless]
        if literals is None or formulas is None:
            return full
        try:
            _, _, by_designator = _analyse(literals, taskless)
        except _Unknown:
            return full
        if any(o.key is None or o.value is None for objects in by_designator.values() for o in objects):
            return full
        named = {p for f in formulas if not isinstance(f, GoalFormula) for p in _named(f)}
        return {
            **full,
            "designatorPropertyKey": sorted({quote(k) for k, _ in named}),
            "designatorPropertyValue": sorted({quote(v) for _, v in named}),
        }

    def select(self, literals: Iterable[Literal], taskless: bool) -> list[Formula] | None:
        """The formulas that can be true given the evidence ``literals`` (parsed
        ``(true, predicate, args)``), or None if the evidence has a shape the
        index does not reason about."""
        try:
            task, keys, by_designator = _analyse(literals, taskless)
        except _Unknown:
            return None
        found: list[Formula]
        if taskless:
            found = [
                f
                for objects in by_designator.values()
                for f in _candidates(self.taskless, objects)
                if _pair_fits(f, objects)
            ]
        else:
            groups = self.groups.get((task["name"], task["goalPattern"]), {})
            failure = task.get("failure")
            found = list(self._goal_formulas(task))
            for designator, objects in by_designator.items():
                group = groups.get(keys[designator])
                if group is not None:
                    found += [
                        f
                        for f in _candidates(group, objects)
                        if (failure is None or getattr(f, "failure", None) == failure) and _pair_fits(f, objects)
                    ]
        if all(isinstance(f, GoalFormula) for f in found):
            # pracmln drops the predicates no formula uses: keep a formula with all of them that cannot be true
            witness = self._witness(task, by_designator, taskless)
            return None if witness is None else [*found, witness]
        return list({id(f): f for f in found}.values())  # a formula once, even if two designators fit it

    def pairs_with(self, task: str, goal_pattern: str, parameter: str, prop: Property) -> list[TaskFormula]:
        """The task formulas of a task, goal pattern and parameter key whose pair has ``prop``."""
        group = self.groups.get((task, goal_pattern), {}).get(parameter)
        return [] if group is None else [f for f in group.by_property.get(prop, ()) if isinstance(f, TaskFormula)]

    def _goal_formulas(self, task: dict[str, str]) -> list[GoalFormula]:
        failure = task.get("failure")
        return [f for f in self.goals.get((task["name"], task["goalPattern"]), ()) if failure in (None, f.failure)]

    def groundings_without_experience(self, literals: Iterable[Literal], taskless: bool) -> int:
        """How many compatible groundings the evidence allows whatever its
        designators' named properties are, so no experience of them: one per
        goal formula the evidence leaves possible, and one per single-property
        formula an open property object could take (none for an evidence shape
        the index does not reason about)."""
        try:
            task, keys, by_designator = _analyse(literals, taskless)
        except _Unknown:
            return 0
        if taskless:
            return 0
        groups = self.groups.get((task["name"], task["goalPattern"]), {})
        failure = task.get("failure")
        count = len(self._goal_formulas(task))
        for designator, objects in by_designator.items():
            group = groups.get(keys[designator])
            open_objects = [o for o in objects if o.key is None or o.value is None]
            if group is None or not open_objects:
                continue
            count += sum(
                1 for f in group.singles if failure in (None, f.failure) for o in open_objects if o.matches(f.property)
            )
        return count

    def _witness(self, task: dict[str, str], by_designator: dict, taskless: bool) -> Formula | None:
        """A formula false in every world the evidence allows, if there is one."""
        if not taskless:
            for (name, pattern), groups in self.groups.items():
                if (name, pattern) != (task["name"], task["goalPattern"]):
                    return next(iter(groups.values())).formulas[0]
            return None  # every formula is of this task and pattern: rare; the whole MLN answers
        designators = list(by_designator.values())
        return next((f for f in self.taskless.formulas if not any(_pair_fits(f, o) for o in designators)), None)
