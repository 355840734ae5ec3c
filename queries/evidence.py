"""Evidence databases for the memory's MLN (thesis listings 4.27-4.31 and 6.1).

A plan's task and designators become ground atoms of the final design
(listing 4.25): the task is the object ``Task``, each goal parameter a
designator object, each of its flattened properties a property object.
Every value goes through :func:`memory_builder.escaping.quote`, the memory's
one escaping rule, so evidence constants match the learned formulas.

    >>> from memory_builder.designator import Designator
    >>> lines = task_atoms("ACHIEVE", "OBJECT-IN-HAND ?OBJ", success=True)
    >>> lines += parameter_atoms("?OBJ", Designator("object", (("TYPE", "MUG"),)), index=0)
    >>> print("\\n".join(lines))
    name(Task,"ACHIEVE")
    failure(Task," ")
    goalPattern(Task,"OBJECT-IN-HAND ?OBJ")
    goalParameter(Designator0,Task)
    goalParameterKey(Designator0,"?OBJ")
    designatorProperty(Property0_0,Designator0)
    propertyKey(Property0_0,"object.TYPE")
    propertyValue(Property0_0,"MUG")
"""

from __future__ import annotations

from collections.abc import Iterable

from memory_builder import mln_design
from memory_builder.designator import Designator
from memory_builder.escaping import quote
from memory_builder.mln_design import NO_FAILURE

TASK = "Task"
#: The property object whose key or value a completion query asks for.
OTHER_PROPERTY = "OtherProperty"
#: Prefix of the open property objects of partly known designators.
UNNAMED_PROPERTY = "UnnamedProperty"


def designator_object(index: int) -> str:
    return f"Designator{index}"


def task_atoms(task: str, goal_pattern: str, success: bool | None = None) -> list[str]:
    """name/goalPattern of the task; ``failure(Task," ")`` when ``success`` is True."""
    atoms = [f"name({TASK},{quote(task)})"]
    if success:
        atoms.append(f"failure({TASK},{quote(NO_FAILURE)})")
    atoms.append(f"goalPattern({TASK},{quote(goal_pattern)})")
    return atoms


def property_atoms(properties: Iterable[tuple[str, str]], designator: str, prefix: str) -> list[str]:
    """Three atoms per flattened property (listing 4.28), on objects ``prefix_j``."""
    properties = list(properties)
    return mln_design.property_atoms(properties, [f"{prefix}_{j}" for j in range(len(properties))], designator)


def parameter_atoms(key: str | None, designator: Designator | list, index: int, with_task: bool = True) -> list[str]:
    """A goal parameter: the designator object, its key and its properties.

    ``designator`` is a :class:`Designator` or already flattened pairs.
    """
    obj = designator_object(index)
    atoms = []
    if with_task:
        if key is None:  # None is for the task-less MLN, which has no goal parameter key
            raise TypeError("a task's goal parameter needs its key")
        atoms += [f"goalParameter({obj},{TASK})", f"goalParameterKey({obj},{quote(key)})"]
    pairs = designator.flatten() if isinstance(designator, Designator) else designator
    return atoms + property_atoms(pairs, obj, f"Property{index}")


def open_property_atoms(index: int, key: str | None = None, name: str = OTHER_PROPERTY) -> list[str]:
    """An extra property object of designator ``index`` whose key (and value) is asked for."""
    atoms = [f"designatorProperty({name},{designator_object(index)})"]
    if key is not None:
        atoms.append(f"propertyKey({name},{quote(key)})")
    return atoms


def unnamed_property_atoms(index: int, designator: Designator | list) -> list[str]:
    """One more property object of designator ``index`` whose key is none of the
    designator's and whose key and value are open: negative evidence
    ``!propertyKey(UnnamedProperty<i>,k)`` for each named key ``k``."""
    pairs = designator.flatten() if isinstance(designator, Designator) else designator
    name = f"{UNNAMED_PROPERTY}{index}"
    keys = dict.fromkeys(k for k, _ in pairs)
    return [f"designatorProperty({name},{designator_object(index)})"] + [
        f"!propertyKey({name},{quote(k)})" for k in keys
    ]
