"""What counts as a success: the intended object (completions) or one the designator describes (informed)."""

from memory_builder.designator import Designator
from sim_eval.plans import Outcome
from sim_eval.sampling import SampledObject
from sim_eval.strategies import OTHER_OBJECT, informed, try_in_turn
from sim_eval.tables import THESIS_TABLES

MUG = SampledObject(3, "mug", "kitchen_sink_block_counter_top", (1.45, 0.9, 0.95))


class FakePlans:
    """Plays back outcomes, one per displacement."""

    def __init__(self, *outcomes):
        self.outcomes, self.asked = list(outcomes), []

    def displace(self, designator, target):
        self.asked.append(designator)
        return self.outcomes.pop(0)


def candidates(n):
    return [Designator("object", (("TYPE", "MUG"), ("N", str(i)))) for i in range(n)]


def test_a_completion_that_displaced_another_mug_is_no_success_and_ends_the_tries():
    plans = FakePlans(
        Outcome(False, "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"), Outcome(True, None, "drawer_fridge_upper", 7)
    )
    row = try_in_turn(plans, MUG, candidates(4))
    assert (row["tries"], row["success"], row["plan_success"]) == (2, 0, 1)
    assert row["failure"] == OTHER_OBJECT and row["displaced"] == 7 and len(plans.asked) == 2


def test_a_completion_that_displaced_the_intended_object_succeeds():
    row = try_in_turn(FakePlans(Outcome(True, None, "kitchen_sink_block_counter_top", 3)), MUG, candidates(2))
    assert (row["tries"], row["success"], row["failure"]) == (1, 1, "")


def test_the_informed_test_accepts_an_object_its_designator_equally_describes():
    same_place = informed(FakePlans(Outcome(True, None, "kitchen_sink_block_counter_top", 8)), MUG, THESIS_TABLES)
    elsewhere = informed(FakePlans(Outcome(True, None, "drawer_fridge_upper", 8)), MUG, THESIS_TABLES)
    failed = informed(FakePlans(Outcome(False, "CRAM-PLAN-FAILURES:MANIPULATION-FAILED")), MUG, THESIS_TABLES)
    assert (same_place["success"], elsewhere["success"], failed["success"]) == (1, 0, 0)
    assert elsewhere["failure"] == OTHER_OBJECT and failed["failure"].endswith("MANIPULATION-FAILED")
    assert failed["displaced"] == ""
