"""Designator completion with backtracking (thesis section 6.3, figures 6.6-6.8).

Starting from the properties a plan knows, *completeKey* asks the memory for
the key of one more property (listing 4.27) and *completeValue* for its value
(listing 4.31); the new property joins the evidence and the walk recurses.
Keys and values are tried best first, so the completions come out best
first; a plan takes the next one after a failed attempt.

A designator is considered **complete** when

* the inferred key is already in the designator ("a property is inferred that
  is already contained"), or is the memory's marker for "no further property";
* no keys or values are left: every remaining one has a probability below
  ``min_probability`` -- by appendix A's condition ``exp(c) >> worlds`` such
  values carry no experience;
* the distribution is uniform over all candidates (the memory does not
  distinguish them; thesis: "a uniform distribution of the remaining keys
  or values").

Only keys and values some *successful* task had beside one of the
designator's properties are offered (:meth:`RobotMemory.seen_in_success`):
the completion draws on successful executions.  Under the thesis's closed
form the others are below ``min_probability`` anyway; calibrated weights give
them a small but real probability, which would send a plan to try them after
every better candidate (docs/calibrated-weights.md).

The walk **backtracks** when the completed designator, or a designator with
a superset of its properties, has been produced already.

A value that would be a hard-coded pose (``<hard coded pose>``) is never
added ("abort if the result would be a hard coded pose"): the walk goes on
with the next value or key, and when nothing but poses remains the
designator built so far is complete.  Real perception results carry a pose,
so every learned object designator has one.

Each completion carries the probability of every key and value it chose and
their product (:class:`~queries.answers.Completion`), and whether the memory
had any experience of the starting designator.

    >>> candidates = memory.complete(mug, "ACHIEVE", "OBJECT-IN-HAND ?OBJ")   # doctest: +SKIP
    >>> first = next(candidates); second = next(candidates)                  # doctest: +SKIP
    >>> first.designator, first.probability                                  # doctest: +SKIP
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

from memory_builder.designator import Designator
from memory_builder.mln_design import HARD_CODED_POSE, NO_OTHER_PROPERTY, NO_PROPERTY, Property

from .answers import Completion, CompletionStep, Distribution


class Completer(Protocol):
    """The questions the completion asks; :class:`~queries.RobotMemory` answers them.

    The memory calls this module, which only calls the memory back.
    """

    def other_key(
        self,
        properties: Sequence[Property],
        task: str | None,
        goal_pattern: str | None,
        parameter: str | None,
        min_probability: float,
    ) -> Distribution:
        """completeKey: the key of one more property."""
        ...

    def other_value(
        self,
        properties: Sequence[Property],
        key: str,
        task: str | None,
        goal_pattern: str | None,
        parameter: str | None,
        min_probability: float,
    ) -> Distribution:
        """completeValue: the value of that property."""
        ...

    def seen_in_success(
        self, properties: Sequence[Property], task: str | None, goal_pattern: str | None, parameter: str | None
    ) -> frozenset[Property] | None:
        """Return the properties successful tasks had beside one of ``properties`` (None: any)."""
        ...


#: Keys the memory uses for designators with fewer than two properties.
MARKER_KEYS = frozenset({NO_PROPERTY[0], NO_OTHER_PROPERTY[0]})

T = TypeVar("T")


class NoCompletionLeft(RuntimeError):
    """Every completion was tried and none made the attempt succeed."""


def complete(
    memory: Completer,
    designator: Designator,
    task: str | None = None,
    goal_pattern: str | None = None,
    parameter: str | None = None,
    *,
    min_probability: float = 1e-6,
    max_properties: int = 32,
) -> Iterator[Completion]:
    """Yield completions of ``designator`` for a task's goal parameter, best first.

    Without ``task`` the task-less MLN answers.  ``parameter`` defaults to the
    goal pattern's only variable.
    """
    produced: list[frozenset] = []
    experience: list[bool] = []  # of the first key query: does the memory know the start?

    def finish(properties: tuple, steps: tuple) -> Iterator[Completion]:
        current = frozenset(properties)
        if any(current <= earlier for earlier in produced):
            return  # backtrack: the same or a superset was tried already
        produced.append(current)
        completed = Designator.from_flat(properties) if properties else Designator(designator.kind, ())
        yield Completion(completed, steps, experience[0])

    def walk(properties: tuple, steps: tuple) -> Iterator[Completion]:
        if len(properties) >= max_properties:
            yield from finish(properties, steps)
            return
        keys = memory.other_key(properties, task, goal_pattern, parameter, 0.0)
        if not experience:
            experience.append(keys.experience)
        present = {k for k, _ in properties}
        succeeded = memory.seen_in_success(properties, task, goal_pattern, parameter)
        succeeded_keys = None if succeeded is None else {k for k, _ in succeeded}
        remaining = [
            (k, p) for k, p in keys.ranking if p >= min_probability and (succeeded_keys is None or k in succeeded_keys)
        ]
        if not remaining or keys.is_uniform():
            yield from finish(properties, steps)
            return
        went_on = False  # did any key end or extend the walk (hard-coded poses do not)?
        for key, key_p in remaining:
            if key in present or key in MARKER_KEYS:
                went_on = True
                yield from finish(properties, steps)
                continue
            values = memory.other_value(properties, key, task, goal_pattern, parameter, 0.0)
            candidates = [
                (v, p)
                for v, p in values.ranking
                if p >= min_probability and (succeeded is None or (key, v) in succeeded)
            ]
            if not candidates or values.is_uniform():
                went_on = True
                yield from finish(properties, steps)
                continue
            for value, value_p in candidates:
                if value == HARD_CODED_POSE:
                    continue  # never added; the walk goes on with the next value or key
                went_on = True
                yield from walk(properties + ((key, value),), steps + (CompletionStep(key, key_p, value, value_p),))
        if not went_on:  # nothing but hard-coded poses remained: complete as it is
            yield from finish(properties, steps)

    return walk(tuple(designator.flatten()), ())


def with_completed_designator(
    memory: Completer,
    designator: Designator,
    attempt: Callable[[Designator], T],
    task: str | None = None,
    goal_pattern: str | None = None,
    parameter: str | None = None,
    *,
    max_tries: int | None = None,
    failures: tuple = (Exception,),
    **options: Any,
) -> tuple[Designator, T]:
    """Try completions until ``attempt`` succeeds; return the designator used and the attempt's result.

    An attempt succeeds when it returns without raising one of ``failures``.
    """
    errors = []
    for tries, candidate in enumerate(complete(memory, designator, task, goal_pattern, parameter, **options), 1):
        try:
            return candidate.designator, attempt(candidate.designator)
        except failures as exc:  # the plan failed: backtrack to the next completion
            errors.append(exc)
        if max_tries is not None and tries >= max_tries:
            break
    raise NoCompletionLeft(
        f"no completion of {designator} succeeded after {len(errors)} "
        f"attempt(s)" + (f"; last failure: {errors[-1]!r}" if errors else "")
    )
