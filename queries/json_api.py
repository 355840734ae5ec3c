"""Questions in CRAM notation in, JSON answers out (docs/queries.md, "Answers").

This is what the ``robot-memory`` query commands and the query service
(:mod:`queries.service`) share, so that both take the same texts and print
the same shapes.

Designators are CRAM notation; a bare property list such as
``'(:type :mug) (:at ((:on "Cupboard")))'`` is an object designator unless a
word of the parameter's name says otherwise (``?LOC``, ``?GOAL-LOCATION`` ->
location, ``?ACTION-DESIGNATOR`` -> action; ``?BLOCK`` stays an object).

    >>> kind_for("?PUTDOWN-LOCATION"), kind_for("?BLOCK")
    ('location', 'object')
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from itertools import islice
from typing import Any

from memory_builder.designator import Designator
from memory_builder.training import MAX_DESIGNATOR_PROPERTIES

from .answers import Completion
from .notation import parse_designator
from .robot_memory import QueryError, QueryTooLarge, RobotMemory

#: The kind of a goal parameter's designator by the words of its variable, as
#: CRAM names them (``?LOC``, ``?PUTDOWN-LOCATION``, ``?ACTION-DESIGNATOR``, ...).
KIND_BY_WORD = {"LOC": "location", "LOCATION": "location", "ACTION": "action", "HUMAN": "human", "PERSON": "human"}

#: The most flattened properties a designator in a question may have, as many
#: as a learned designator may have (docs/hardening.md): a question's work
#: grows with the pairs of its properties.
MAX_PROPERTIES = MAX_DESIGNATOR_PROPERTIES
#: The most goal parameters a question may name.
MAX_PARAMETERS = 16


def valid_text(value: str, what: str) -> str:
    r"""Return ``value`` if it is text that can be written out (UTF-8), else raise :class:`QueryError`.

    A lone surrogate (JSON ``"\ud800"``, a command-line byte that is not
    UTF-8) can be neither a memory's constant nor printed.
    """
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as exc:
        raise QueryError(
            f"{what} is not valid text: {value[max(exc.start - 10, 0) : exc.end + 10]!r} holds "
            f"{value[exc.start : exc.end]!r} at position {exc.start} (a lone surrogate, or bytes that are not UTF-8)"
        ) from None
    return value


def _task(task: str | None, goal: str | None) -> None:
    for value, what in ((task, "the task"), (goal, "the goal pattern")):
        if value is not None:
            valid_text(value, what)


def kind_for(parameter: str) -> str:
    """``?OBJ``, ``?BLOCK`` -> object; ``?LOC``, ``?GOAL-LOC`` -> location; ..."""
    words = parameter.lstrip("?").upper().split("-")
    return next((KIND_BY_WORD[w] for w in words if w in KIND_BY_WORD), "object")


def designator(text: str, kind: str, what: str) -> Designator:
    """Return ``text`` parsed as a designator of at most :data:`MAX_PROPERTIES` properties.

    Raise :class:`~queries.notation.DesignatorSyntaxError` if it is not CRAM
    notation, and :class:`QueryTooLarge` if it has more properties.
    """
    parsed = parse_designator(valid_text(text, what), default_kind=kind)
    if len(parsed.flatten()) > MAX_PROPERTIES:
        raise QueryTooLarge(f"{what} has {len(parsed.flatten())} properties, more than the limit of {MAX_PROPERTIES}")
    return parsed


def parameters(texts: Mapping[str, str] | None) -> dict[str, Designator]:
    """Goal parameters by key (``?OBJ``), each a designator in CRAM notation."""
    out = {}
    if len(texts or {}) > MAX_PARAMETERS:
        raise QueryTooLarge(f"{len(texts or {})} goal parameters, more than the limit of {MAX_PARAMETERS}")
    for key, text in (texts or {}).items():
        valid_text(key, "a goal parameter's key")
        if not key:
            raise QueryError("a goal parameter needs a key such as ?OBJ")
        out[key] = designator(text, kind_for(key), f"parameter {key}")
    return out


def success(memory: RobotMemory, task: str, goal: str, params: Mapping[str, str] | None = None) -> dict:
    """``{"experience", "success", "failures": [{"value", "probability"}]}`` (listing 4.30)."""
    _task(task, goal)
    return memory.success_probability(task, goal, parameters(params)).to_json()


def expect(
    memory: RobotMemory,
    location: str,
    task: str | None = None,
    goal: str | None = None,
    property_key: str = "object.TYPE",
) -> dict:
    """``{"experience", "ranking": [{"value", "probability"}]}`` (listing 4.29)."""
    _task(task, goal)
    where = designator(location, "location", "location")
    return memory.expected_objects(where, task, goal, property_key=valid_text(property_key, "the property")).to_json()


def query(
    memory: RobotMemory,
    queries: Sequence[str],
    task: str | None = None,
    goal: str | None = None,
    params: Mapping[str, str] | None = None,
    success: bool | None = None,
    evidence: Sequence[str] = (),
) -> dict:
    """Answer a general query (listing 6.1): ``{"experience", "results": [{"atom", "probability"}]}``.

    The atoms are sorted (pracmln's order changes from run to run).
    """
    if not queries:
        raise QueryError("a general query needs at least one query (a predicate, an atom or a formula)")
    _task(task, goal)
    for item in [*queries, *evidence]:
        valid_text(item, "a query or evidence atom")
    answer = memory.query(list(queries), task, goal, parameters(params), success, list(evidence))
    results = [{"atom": str(atom), "probability": float(p)} for atom, p in sorted(answer.results.items())]
    return {"experience": answer.experience, "results": results}


class CompletionWalk:
    """The completions of one goal parameter's designator, best first, one at a time (thesis section 6.3).

    They are what a plan asks for again after a failed attempt.

    ``experience`` is that of the walk's start: False when the memory knows
    nothing of the designator.
    """

    def __init__(
        self,
        memory: RobotMemory,
        parameter: str,
        text: str,
        task: str | None = None,
        goal: str | None = None,
    ) -> None:
        if not parameter:
            raise QueryError("a completion needs the goal parameter's key, such as ?OBJ")
        valid_text(parameter, "the goal parameter")
        _task(task, goal)
        self.memory, self._task, self._goal, self._parameter = memory, task, goal, parameter
        self._designator = designator(text, kind_for(parameter), f"parameter {parameter}")
        self._candidates: Iterator[Completion] = memory.complete(self._designator, task, goal, parameter)
        self._experience: bool | None = None
        self.produced = 0

    def next(self) -> dict[str, Any] | None:
        """Return the next candidate's JSON, or None when the walk has none left.

        The JSON has ``designator``, ``probability``, ``steps`` and ``experience``.
        """
        candidate = next(self._candidates, None)
        if candidate is None:
            return None
        self.produced += 1
        self._experience = candidate.experience
        return candidate.to_json()

    @property
    def experience(self) -> bool:
        """False when the memory knows nothing of the walk's start (asked of it before the first candidate)."""
        if self._experience is None:  # no candidate yet: ask the walk's first question
            flat = self._designator.flatten()
            self._experience = self.memory.other_key(flat, self._task, self._goal, self._parameter, 0.0).experience
        return self._experience


def complete(
    memory: RobotMemory,
    parameter: str,
    text: str,
    task: str | None = None,
    goal: str | None = None,
    count: int = 5,
) -> dict:
    """``{"experience", "candidates": [...]}``: the ``count`` best completions."""
    if count < 0:
        raise QueryError(f"the number of candidates must be 0 or more, not {count}")
    walk = CompletionWalk(memory, parameter, text, task, goal)
    candidates = list(islice(iter(walk.next, None), count))
    return {"experience": walk.experience, "candidates": candidates}
