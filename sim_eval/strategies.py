"""The strategies of the evaluation (thesis section 7.1.1): what the robot does with each object of a kitchen.

Each strategy gives one CSV row per object.

* **training** and the **informed** test -- displace the object to the
  ``pancake_table`` with its training object designator;
* **naive** completion test -- the test object designator (no location) is
  completed with the rows of table 7.2 in table order until a displacement
  succeeds, counting the tries;
* **mln** completion test -- the test object designator (no location, a
  dummy property) is completed by the memory for the ``?OBJ`` parameter of
  ``achieve (loc ?obj ?loc)`` (section 6.3, with backtracking); the robot
  displaces the object with each completion in turn until one succeeds or
  no completion is left, counting the tries;
* **theory** (the theoretical test) -- no plan runs.  Per object: the
  estimated success of ``achieve (loc ?obj ?loc)`` given the training object
  designator alone (as listing 4.30 conditions on the object only); the rank of the object's type among
  the objects expected for ``perceive-object (a ?obj-desig)`` given only the
  training object's location; the MLN and the naive completion, a try
  succeeding when its location equals the training designator's;
* **estimate** -- no plan runs: the theoretical test's success estimate
  alone, for the test kitchens that only the informed test and the success
  estimate are run in (:mod:`sim_eval.protocol`).

A completion attempt counts as a success (``success``) only when the plan
succeeded *and* put down the intended object; in training and the informed
test, an object the training designator equally describes (same type, same
location) counts too.  ``plan_success`` is what the plan itself reported
(and what its log says).  Designators go into the CSV
files in CRAM notation (:func:`queries.to_cram`).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from memory_builder.designator import Designator
from queries import RobotMemory, to_cram
from sim_eval.plans import Outcome, Plans
from sim_eval.sampling import SampledObject, location_designator
from sim_eval.tables import TARGET_LOCATION_NAME, TARGET_LOCATION_TYPE, Tables

#: One object's test: run plans for it, return its CSV row (without the kitchen columns).
Strategy = Callable[[Plans | None, SampledObject, Tables], dict[str, Any]]
#: The top-level plan of the evaluation as the memory names it, and its object parameter.
DISPLACE = ("ACHIEVE", "LOC ?OBJ ?LOC")
OBJECT_PARAMETER = "?OBJ"
#: The perception plan whose parameter the expected objects are asked for.
PERCEIVE = ("PERCEIVE-OBJECT", "A ?OBJ-DESIG")


def target_designator() -> Designator:
    """Return the location every object is displaced to (section 7.1.1)."""
    return Designator("location", (("ON", TARGET_LOCATION_TYPE), ("NAME", TARGET_LOCATION_NAME)))


#: The ``failure`` column of a plan that succeeded with another object than the intended one.
OTHER_OBJECT = "another object displaced"


def _outcome_columns(outcome: Outcome, obj: SampledObject, strict: bool) -> dict[str, Any]:
    """Return the CSV columns of one displacement.

    ``plan_success`` is what the plan
    reported (and its log says); ``success`` also asks that the displaced object
    was the intended one (``strict``) or one the designator equally describes,
    of its type at its location (the informed test's designator cannot tell
    two mugs on one counter top apart).
    """
    if strict:
        intended = outcome.success and outcome.displaced == obj.index
    else:
        intended = outcome.success and outcome.found_at == obj.location
    return {
        "success": int(intended),
        "plan_success": int(outcome.success),
        "failure": outcome.failure or ("" if intended else OTHER_OBJECT),
        "found_at": outcome.found_at or "",
        "displaced": "" if outcome.displaced is None else outcome.displaced,
    }


def informed(plans: Plans | None, obj: SampledObject, tables: Tables) -> dict[str, Any]:
    """Training and informed test: displace with the training object designator."""
    assert plans is not None, "the informed test runs plans"
    designator = obj.training_designator(tables)
    outcome = plans.displace(designator, target_designator())
    return {"designator": to_cram(designator), **_outcome_columns(outcome, obj, strict=False)}


def try_in_turn(plans: Plans, obj: SampledObject, candidates: Iterable[Designator]) -> dict[str, Any]:
    """Displace with each candidate designator until a plan succeeds; count the tries.

    The robot stops at the first plan that reports success, as a plan would;
    the row counts a success only if that plan displaced ``obj`` itself.
    """
    tries, outcome, designator = 0, Outcome(False, "no candidate"), None
    for designator in candidates:
        tries += 1
        outcome = plans.displace(designator, target_designator())
        if outcome.success:
            break
    columns = _outcome_columns(outcome, obj, strict=True)
    return {"designator": to_cram(designator) if designator else "", "tries": tries, **columns}


def naive_candidates(obj: SampledObject, tables: Tables) -> Iterator[Designator]:
    """Return the naive completion: the test designator with each row of table 7.2, in table order."""
    test = obj.test_designator(tables)
    return (test.with_property("AT", location_designator(loc.name, tables)) for loc in tables.locations)


def naive(plans: Plans | None, obj: SampledObject, tables: Tables) -> dict[str, Any]:
    """Naive completion test: complete the test designator with each row of table 7.2 in turn."""
    assert plans is not None, "the naive completion test runs plans"
    return try_in_turn(plans, obj, naive_candidates(obj, tables))


def mln_candidates(memory: RobotMemory, obj: SampledObject, tables: Tables) -> Iterator[Designator]:
    """Return the memory's completions of the test designator, best first (section 6.3)."""
    return (c.designator for c in memory.complete(obj.test_designator(tables), *DISPLACE, OBJECT_PARAMETER))


def same_location(a: Designator | str | None, b: Designator | str | None) -> bool:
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
    """Return the MLN completion test: displace with each completion until one succeeds."""

    def strategy(plans: Plans | None, obj: SampledObject, tables: Tables) -> dict[str, Any]:
        assert plans is not None, "the MLN completion test runs plans"
        return try_in_turn(plans, obj, mln_candidates(memory, obj, tables))

    return strategy


def estimate_columns(memory: RobotMemory, obj: SampledObject, tables: Tables) -> dict[str, Any]:
    """Return the estimated success of displacing ``obj`` with its training designator alone (listing 4.30)."""
    training = obj.training_designator(tables)
    estimate = memory.success_probability(*DISPLACE, {OBJECT_PARAMETER: training})
    return {
        "designator": to_cram(training),
        "estimated_success": estimate.success,
        "experience": int(estimate.experience),
    }


def success_estimate(memory: RobotMemory) -> Strategy:
    """Return the estimate phase: the theoretical test's success estimate alone."""
    return lambda plans, obj, tables: estimate_columns(memory, obj, tables)


def theoretical(memory: RobotMemory) -> Strategy:
    """Return the theoretical test: inferences only, compared with the training designator."""

    def strategy(plans: Plans | None, obj: SampledObject, tables: Tables) -> dict[str, Any]:
        estimated = estimate_columns(memory, obj, tables)
        location = obj.training_designator(tables).get("AT")
        assert isinstance(location, Designator)
        expected = memory.expected_objects(location, *PERCEIVE)
        rank = expected.rank(tables.object_type(obj.type).symbol)
        mln_success, mln_tries = tries_until(mln_candidates(memory, obj, tables), location)
        naive_success, naive_tries = tries_until(naive_candidates(obj, tables), location)
        return {
            **estimated,
            "type_rank": rank if rank is not None else "",
            "types_expected": len(expected.ranking),
            "best_type": expected.best or "",
            "mln_success": int(mln_success),
            "mln_tries": mln_tries,
            "naive_success": int(naive_success),
            "naive_tries": naive_tries,
        }

    return strategy


STRATEGIES: dict[str, Strategy] = {"training": informed, "informed": informed, "naive": naive}
#: Phases whose strategy is made from the memory directory, once the training is done.
MEMORY_STRATEGIES: dict[str, Callable[[Path], Strategy]] = {
    "mln": lambda directory: mln_completion(RobotMemory(directory)),
    "theory": lambda directory: theoretical(RobotMemory(directory)),
    "estimate": lambda directory: success_estimate(RobotMemory(directory)),
}


def strategy_for(phase: str, memory_dir: Path) -> Strategy:
    """Return the strategy of ``phase``; the memory's are made on first use, after the training."""
    if phase in STRATEGIES:
        return STRATEGIES[phase]
    make = functools.cache(lambda: MEMORY_STRATEGIES[phase](memory_dir))
    return lambda plans, obj, tables: make()(plans, obj, tables)
