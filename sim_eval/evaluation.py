"""The tests that ask the learned memory (thesis section 7.1.1): MLN completion and theory.

* **mln** completion test -- the test object designator (no location, a
  dummy property) is completed by the memory for the ``?OBJ`` parameter of
  ``achieve (loc ?obj ?loc)`` (section 6.3, with backtracking); the robot
  displaces the object with each completion in turn until one succeeds or
  no completion is left, counting the tries;
* **theory** (the theoretical test) -- no plan runs.  Per object: the
  estimated success of ``achieve (loc ?obj ?loc)`` with the training
  designator and the ``pancake_table``; the rank of the object's type among
  the objects expected for ``perceive-object (a ?obj-desig)`` given only the
  training object's location; the MLN and the naive completion, a try
  succeeding when its location equals the training designator's.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Optional

from memory_builder.designator import Designator
from queries import RobotMemory
from sim_eval.plans import Plans
from sim_eval.protocol import Strategy, designator_text, naive_candidates, target_designator, try_in_turn
from sim_eval.sampling import SampledObject
from sim_eval.tables import Tables

#: The top-level plan of the evaluation as the memory names it, and its object parameter.
DISPLACE = ("ACHIEVE", "LOC ?OBJ ?LOC")
OBJECT_PARAMETER = "?OBJ"
#: The perception plan whose parameter the expected objects are asked for.
PERCEIVE = ("PERCEIVE-OBJECT", "A ?OBJ-DESIG")


def mln_candidates(memory: RobotMemory, obj: SampledObject, tables: Tables) -> Iterator[Designator]:
    """The memory's completions of the test designator, best first (section 6.3)."""
    return (c.designator for c in memory.complete(obj.test_designator(tables), *DISPLACE, OBJECT_PARAMETER))


def same_location(a: Optional[Designator | str], b: Optional[Designator | str]) -> bool:
    """Whether two ``AT`` values describe the same location (property order aside)."""
    if not isinstance(a, Designator) or not isinstance(b, Designator):
        return False
    return frozenset(a.flatten()) == frozenset(b.flatten())


def tries_until(candidates: Iterable[Designator], location: Designator) -> tuple[bool, int]:
    """Completion in theory: (success, tries) until a candidate's ``AT`` is ``location``."""
    tries = 0
    for candidate in candidates:
        tries += 1
        if same_location(candidate.get("AT"), location):
            return True, tries
    return False, tries


def mln_completion(memory: RobotMemory) -> Strategy:
    """The MLN completion test: displace with each completion until one succeeds."""
    def strategy(plans: Optional[Plans], obj: SampledObject, tables: Tables) -> dict[str, Any]:
        assert plans is not None, "the MLN completion test runs plans"
        return try_in_turn(plans, mln_candidates(memory, obj, tables))
    return strategy


def theoretical(memory: RobotMemory) -> Strategy:
    """The theoretical test: inferences only, compared with the training designator."""
    def strategy(plans: Optional[Plans], obj: SampledObject, tables: Tables) -> dict[str, Any]:
        training = obj.training_designator(tables)
        location = training.get("AT")
        assert isinstance(location, Designator)
        estimate = memory.success_probability(
            *DISPLACE, {OBJECT_PARAMETER: training, "?LOC": target_designator()})
        expected = memory.expected_objects(location, *PERCEIVE)
        rank = expected.rank(tables.object_type(obj.type).symbol)
        mln_success, mln_tries = tries_until(mln_candidates(memory, obj, tables), location)
        naive_success, naive_tries = tries_until(naive_candidates(obj, tables), location)
        return {"designator": designator_text(training),
                "estimated_success": estimate.success, "experience": int(estimate.experience),
                "type_rank": rank if rank is not None else "", "types_expected": len(expected.ranking),
                "best_type": expected.best or "",
                "mln_success": int(mln_success), "mln_tries": mln_tries,
                "naive_success": int(naive_success), "naive_tries": naive_tries}
    return strategy


#: Phases whose strategy is made from the memory directory, once the training is done.
MEMORY_STRATEGIES: dict[str, Callable[[Path], Strategy]] = {
    "mln": lambda directory: mln_completion(RobotMemory(directory)),
    "theory": lambda directory: theoretical(RobotMemory(directory)),
}
