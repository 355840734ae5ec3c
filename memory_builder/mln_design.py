"""The MLN design of thesis section 4.6 (listings 4.25, 4.26 and 4.28).

One training database, and one formula, per unordered pair of flattened
properties of one goal-parameter designator of one task.  A formula is the
conjunction of the database's atoms with the objects (task, designator,
designator properties) replaced by variables; every value is a constant made
by :func:`memory_builder.escaping.quote`.

Marker constants:

* ``NO_FAILURE = " "`` -- the failure of a successful task (the thesis's
  value; pracmln cannot parse an empty quoted constant, docs/pracmln-on-python311.md §9);
* ``UNSEEN_FAILURE = "<unseen failure>"`` -- the outcome the back-off weights
  give a goal that has never failed, so that its success estimate follows the
  rule of succession (:mod:`memory_builder.backoff`) instead of being 1;
* ``NO_GOAL_PATTERN = " "`` -- a task without goal pattern (log format §5.2);
* ``HARD_CODED_POSE = "<hard coded pose>"`` -- replaces poses in the map
  frame (log format §5.9 item 2).  The thesis text spells it ``<hard-coded-pose>``,
  its code (Python preprocessor and Lisp completion) ``<hard coded pose>``;
  we follow the code, as the log format does (docs/log-format.md §7), so the Lisp side still
  recognises it.

Shapes beyond the thesis (its section 8), chosen so that every training
database has the same objects (one task, one designator, two designator
properties) and every formula fixes all their atoms -- see :mod:`training`:

* a designator with one property ``(k, v)`` pairs it with
  ``NO_PROPERTY = ("<no property>", " ")``;
* a task without parameters gets a designator with key ``NO_PARAMETER = " "``
  and the property pair ``NO_PROPERTY``/``NO_OTHER_PROPERTY =
  ("<no other property>", " ")``.

The task-less MLN (thesis section 6.2, footnote 4) keeps only the three
designator-property predicates and the property part of each formula.
"""

from __future__ import annotations

from typing import NamedTuple

from .escaping import quote

NO_FAILURE = " "
UNSEEN_FAILURE = "<unseen failure>"
NO_GOAL_PATTERN = " "
HARD_CODED_POSE = "<hard coded pose>"
NO_PARAMETER = " "
NO_PROPERTY = ("<no property>", " ")
NO_OTHER_PROPERTY = ("<no other property>", " ")

#: Listing 4.25, with the functional constraints.
PREDICATES: tuple[str, ...] = (
    "name(task,taskName!)",
    "failure(task,failureName!)",
    "goalPattern(task,goalPattern!)",
    "goalParameter(designator,task!)",
    "goalParameterKey(designator,goalParameter!)",
    "designatorProperty(designatorProperty,designator?)",
    "propertyKey(designatorProperty,designatorPropertyKey!)",
    "propertyValue(designatorProperty,designatorPropertyValue!)",
)
TASKLESS_PREDICATES: tuple[str, ...] = PREDICATES[5:]

#: The objects of every training database (listing 4.28 uses log IDs; fixed
#: names keep the domains of all databases equal, appendix A condition 4).
TASK, DESIGNATOR, PROPERTIES = "Task", "Designator", ("Property0", "Property1")

Property = tuple[str, str]


class TasklessFormula(NamedTuple):
    """A canonical (sorted) pair of flattened designator properties."""

    first: Property
    second: Property


class TaskFormula(NamedTuple):
    """Task information plus a property pair: one formula of listing 4.26."""

    name: str
    failure: str
    goal_pattern: str
    parameter: str
    properties: TasklessFormula


class SingleFormula(NamedTuple):
    """Task information plus one property: the single-property formula of the back-off weights.

    The back-off weights are :mod:`memory_builder.backoff`'s; the formula is a
    conjunction like listing 4.26 with one property object.
    """

    name: str
    failure: str
    goal_pattern: str
    parameter: str
    property: Property


class GoalFormula(NamedTuple):
    """A goal and an outcome, ``name(?t,N) ^ failure(?t,F) ^ goalPattern(?t,G)``.

    It is the intercept of the calibrated weights (:mod:`memory_builder.calibration`).
    """

    name: str
    failure: str
    goal_pattern: str


#: A literal of the final design as data: predicate name and arguments (constants quoted).
Atom = tuple[str, tuple[str, ...]]
#: The variables of a formula (listing 4.26).
VARIABLES = ("?t", "?d", ("?p0", "?p1"))


def atom_text(atom: Atom) -> str:
    """``propertyKey(?p0,"object.TYPE")``."""
    return f"{atom[0]}({','.join(atom[1])})"


def property_literals(properties, objects, designator: str) -> list[Atom]:
    """Return three atoms per (key, value) property, the i-th on property object ``objects[i]`` of ``designator``.

    The atoms are those of listing 4.28.
    """
    atoms: list[Atom] = []
    for obj, (key, value) in zip(objects, properties):
        atoms += [
            ("designatorProperty", (obj, designator)),
            ("propertyKey", (obj, quote(key))),
            ("propertyValue", (obj, quote(value))),
        ]
    return atoms


def property_atoms(properties, objects, designator: str) -> list[str]:
    """:func:`property_literals` as text."""
    return [atom_text(a) for a in property_literals(properties, objects, designator)]


def _task_literals(f: TaskFormula | SingleFormula, task: str, designator: str) -> list[Atom]:
    return [
        ("name", (task, quote(f.name))),
        ("failure", (task, quote(f.failure))),
        ("goalPattern", (task, quote(f.goal_pattern))),
        ("goalParameter", (designator, task)),
        ("goalParameterKey", (designator, quote(f.parameter))),
    ]


def formula_literals(f: TaskFormula | SingleFormula | GoalFormula | TasklessFormula) -> list[Atom]:
    """Return the conjunction of a formula of the task MLN or of the task-less MLN, literal by literal.

    The task MLN's formulas are those of listing 4.26, the task-less MLN's those
    of thesis 6.2, footnote 4.
    """
    task, designator, objects = VARIABLES
    if isinstance(f, SingleFormula):
        return _task_literals(f, task, designator) + property_literals([f.property], objects, designator)
    if isinstance(f, GoalFormula):
        return [
            ("name", (task, quote(f.name))),
            ("failure", (task, quote(f.failure))),
            ("goalPattern", (task, quote(f.goal_pattern))),
        ]
    if isinstance(f, TaskFormula):
        return _task_literals(f, task, designator) + property_literals(f.properties, objects, designator)
    return property_literals(f, objects, designator)


def formula_order(f: TaskFormula | SingleFormula | GoalFormula | TasklessFormula) -> tuple:
    """Return a sort key for the formulas of one MLN.

    A single-property formula sorts as a pair formula of its one property would
    (pair and goal formulas as tuples).
    """
    if isinstance(f, SingleFormula):
        return (*f[:4], (f.property,))
    return f


def task_formula(f: TaskFormula | SingleFormula | GoalFormula) -> str:
    """Return the formula text (without weight) of listing 4.26."""
    return " ^ ".join(atom_text(a) for a in formula_literals(f))


def task_database(f: TaskFormula) -> list[str]:
    """Return the training database of listing 4.28, one ground atom per line."""
    return [
        atom_text(a)
        for a in _task_literals(f, TASK, DESIGNATOR) + property_literals(f.properties, PROPERTIES, DESIGNATOR)
    ]


def taskless_formula(f: TasklessFormula) -> str:
    """Return the task-less formula (thesis 6.2, footnote 4)."""
    return " ^ ".join(atom_text(a) for a in formula_literals(f))


def taskless_database(f: TasklessFormula) -> list[str]:
    """Return the task-less training database."""
    return property_atoms(f, PROPERTIES, DESIGNATOR)
