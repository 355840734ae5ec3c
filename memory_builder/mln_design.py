"""The MLN design of thesis section 4.6 (listings 4.25, 4.26 and 4.28).

One training database, and one formula, per unordered pair of flattened
properties of one goal-parameter designator of one task.  A formula is the
conjunction of the database's atoms with the objects (task, designator,
designator properties) replaced by variables; every value is a constant made
by :func:`memory_builder.escaping.quote`.

Marker constants:

* ``NO_FAILURE = " "`` -- the failure of a successful task (the thesis's
  value; pracmln cannot parse an empty quoted constant, docs/pracmln-on-python311.md §9);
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


def property_atoms(properties, objects, designator: str) -> list[str]:
    """Three atoms per (key, value) property, the i-th on property object
    ``objects[i]`` of ``designator`` (listing 4.28)."""
    atoms = []
    for obj, (key, value) in zip(objects, properties):
        atoms += [
            f"designatorProperty({obj},{designator})",
            f"propertyKey({obj},{quote(key)})",
            f"propertyValue({obj},{quote(value)})",
        ]
    return atoms


def _task_atoms(f: TaskFormula, task: str, designator: str) -> list[str]:
    return [
        f"name({task},{quote(f.name)})",
        f"failure({task},{quote(f.failure)})",
        f"goalPattern({task},{quote(f.goal_pattern)})",
        f"goalParameter({designator},{task})",
        f"goalParameterKey({designator},{quote(f.parameter)})",
    ]


def task_formula(f: TaskFormula) -> str:
    """The formula text (without weight) of listing 4.26."""
    return " ^ ".join(_task_atoms(f, "?t", "?d") + property_atoms(f.properties, ("?p0", "?p1"), "?d"))


def task_database(f: TaskFormula) -> list[str]:
    """The training database of listing 4.28, one ground atom per line."""
    return _task_atoms(f, TASK, DESIGNATOR) + property_atoms(f.properties, PROPERTIES, DESIGNATOR)


def taskless_formula(f: TasklessFormula) -> str:
    """The task-less formula (thesis 6.2, footnote 4)."""
    return " ^ ".join(property_atoms(f, ("?p0", "?p1"), "?d"))


def taskless_database(f: TasklessFormula) -> list[str]:
    """The task-less training database."""
    return property_atoms(f, PROPERTIES, DESIGNATOR)
