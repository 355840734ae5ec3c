r"""A question to the memory, as a value (thesis listings 4.27-4.31 and 6.1).

A plan asks about a task -- its name, its goal pattern, perhaps that it
succeeded -- and the designators of its goal parameters; without a task it
asks about designators alone, and the task-less MLN answers (thesis 6.2,
footnote 4).  A :class:`Question` holds exactly that.  Each designator
(:class:`DesignatorEvidence`) has its goal-parameter key and its property
objects (:class:`PropertyObject`), each with a fixed or an open key and
value and the keys it cannot have.

The question renders itself as the final design's evidence (listing 4.25):
the task is the object ``Task``, the i-th designator ``Designator<i>``, its
j-th named property ``Property<i>_<j>``.  It gives both the ground literals
for pracmln's database (:meth:`Question.literals`) and their text
(:meth:`Question.atoms`).  The formula indexes (:mod:`queries.formula_index`) read
the question itself, so no evidence text is parsed back into structure.
Every value goes through :func:`memory_builder.escaping.quote`, the memory's
one escaping rule, so that evidence constants match the learned formulas.

    >>> question = Question("ACHIEVE", "OBJECT-IN-HAND ?OBJ", success=True)
    >>> question = question.with_designator("?OBJ", [("object.TYPE", "MUG")])
    >>> print("\n".join(question.atoms()))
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

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

from memory_builder.escaping import quote
from memory_builder.mln_design import NO_FAILURE, Atom, Property, atom_text

TASK = "Task"
#: The property object whose key or value a completion or expected-objects question asks for.
OTHER_PROPERTY = "OtherProperty"
#: Prefix of the open property objects of partly known designators.
UNNAMED_PROPERTY = "UnnamedProperty"
#: One evidence literal as pracmln's database takes it: (true, predicate, arguments).
Literal = tuple[bool, str, list[str]]


@dataclass(frozen=True)
class PropertyObject:
    """A property object of a designator: a key and a value, each fixed or open (None)."""

    name: str
    key: str | None = None
    value: str | None = None
    #: keys it cannot have (negative evidence ``!propertyKey(P,k)``)
    excluded: tuple[str, ...] = ()

    @property
    def named(self) -> bool:
        """Key and value are both fixed: a property the caller named."""
        return self.key is not None and self.value is not None

    def matches(self, prop: Property) -> bool:
        """Return whether the property object can be ``prop``."""
        key, value = prop
        return self.key in (None, key) and key not in self.excluded and self.value in (None, value)

    def atoms(self, designator: str) -> list[tuple[bool, Atom]]:
        """Its evidence: attached to ``designator``, then its key, its value, the excluded keys."""
        out: list[tuple[bool, Atom]] = [(True, ("designatorProperty", (self.name, designator)))]
        if self.key is not None:
            out.append((True, ("propertyKey", (self.name, quote(self.key)))))
        if self.value is not None:
            out.append((True, ("propertyValue", (self.name, quote(self.value)))))
        out += [(False, ("propertyKey", (self.name, quote(k)))) for k in self.excluded]
        return out


@dataclass(frozen=True)
class DesignatorEvidence:
    """A designator of the question: its object, goal-parameter key and property objects.

    The key is None in a task-less question.
    """

    name: str
    key: str | None
    properties: tuple[PropertyObject, ...] = ()

    def atoms(self) -> list[tuple[bool, Atom]]:
        """Its evidence: the goal parameter (with a task), then each property object."""
        out: list[tuple[bool, Atom]] = []
        if self.key is not None:
            out += [
                (True, ("goalParameter", (self.name, TASK))),
                (True, ("goalParameterKey", (self.name, quote(self.key)))),
            ]
        for prop in self.properties:
            out += prop.atoms(self.name)
        return out


@dataclass(frozen=True)
class Question:
    """What a plan asks (module docstring); ``task`` None asks the task-less MLN."""

    task: str | None = None
    goal_pattern: str | None = None
    #: True: only successful executions (``failure(Task," ")``); None: any outcome
    success: bool | None = None
    designators: tuple[DesignatorEvidence, ...] = ()
    #: further evidence atoms of a general question, as text (pracmln parses them)
    extra: tuple[str, ...] = ()

    @property
    def taskless(self) -> bool:
        """No task: the task-less MLN answers."""
        return self.task is None

    def with_designator(self, key: str | None, properties: Iterable[tuple[str, str]]) -> Question:
        """Return the question with one more designator, with these flattened properties named.

        ``key`` is its goal-parameter key (None in a task-less question).
        """
        if key is None and not self.taskless:
            raise TypeError("a task's goal parameter needs its key")
        index = len(self.designators)
        objects = tuple(PropertyObject(f"Property{index}_{j}", k, v) for j, (k, v) in enumerate(properties))
        return replace(self, designators=(*self.designators, DesignatorEvidence(f"Designator{index}", key, objects)))

    def with_property(self, index: int, prop: PropertyObject) -> Question:
        """Designator ``index`` with one more property object."""
        designators = list(self.designators)
        target = designators[index]
        designators[index] = replace(target, properties=(*target.properties, prop))
        return replace(self, designators=tuple(designators))

    def with_open_property(self, index: int, key: str | None = None, name: str = OTHER_PROPERTY) -> Question:
        """Designator ``index`` with a property object whose key (if None) and value are asked for."""
        return self.with_property(index, PropertyObject(name, key))

    def with_unnamed_property(self, index: int) -> Question:
        """Designator ``index`` with one more open property object (a partly known designator).

        The new object's key and value are open, and its key is none of the
        designator's named keys.
        """
        named = dict.fromkeys(p.key for p in self.designators[index].properties if p.key is not None and p.named)
        return self.with_property(index, PropertyObject(f"{UNNAMED_PROPERTY}{index}", excluded=tuple(named)))

    def with_extra(self, atoms: Sequence[str]) -> Question:
        """Return the question with further evidence atoms (text)."""
        return replace(self, extra=(*self.extra, *atoms))

    # -- rendering ------------------------------------------------------------------
    def _task_atoms(self) -> list[tuple[bool, Atom]]:
        if self.task is None:
            return []
        if self.goal_pattern is None:
            raise ValueError(f"task {self.task!r} needs its goal pattern")
        out: list[tuple[bool, Atom]] = [(True, ("name", (TASK, quote(self.task))))]
        if self.success:
            out.append((True, ("failure", (TASK, quote(NO_FAILURE)))))
        out.append((True, ("goalPattern", (TASK, quote(self.goal_pattern)))))
        return out

    def _designator_atoms(self) -> list[tuple[bool, Atom]]:
        return [atom for d in self.designators for atom in d.atoms()]

    def literals(self, extra: Sequence[Literal] = ()) -> list[Literal]:
        """Return the evidence as pracmln literals: the task's, ``extra``, then the designators'.

        ``extra`` holds the parsed :attr:`extra` atoms.
        """

        def literal(true: bool, atom: Atom) -> Literal:
            return (true, atom[0], list(atom[1]))

        return [
            *(literal(t, a) for t, a in self._task_atoms()),
            *extra,
            *(literal(t, a) for t, a in self._designator_atoms()),
        ]

    def atoms(self) -> list[str]:
        """Return the evidence as text, in the order of :meth:`literals`."""

        def text(true: bool, atom: Atom) -> str:
            return atom_text(atom) if true else "!" + atom_text(atom)

        return [
            *(text(t, a) for t, a in self._task_atoms()),
            *self.extra,
            *(text(t, a) for t, a in self._designator_atoms()),
        ]
