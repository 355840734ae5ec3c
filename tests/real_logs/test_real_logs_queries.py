"""Queries on a memory learned from the public real robot logs
(docs/real-logs.md): a success question about a real task and parameter that
the robots both did and failed answers with experience and a probability
strictly between 0 and 1, equal to what the counts the test takes from the
OWL files imply."""

from __future__ import annotations

import math
from collections import Counter

import pytest
from rdflib import Literal

from memory_builder import learn
from memory_builder.mln_design import NO_FAILURE
from memory_builder.normalise import DEFAULT_DROPPED_CONTEXTS, normalise_text
from memory_builder.owl_reader import local_name
from memory_builder.task_tree import ANNOTATION_KEY
from queries import Designator, RobotMemory
from tests.helpers.real_logs import SEMREC_RUNS, owl_of, owl_triples

pytestmark = pytest.mark.slow  # learns all real runs


@pytest.fixture(scope="module")
def real_memory(reallogs, tmp_path_factory):
    """The real runs learned with the thesis's closed form, whose answers the counts give."""
    directory = tmp_path_factory.mktemp("real") / "memory"
    summary = learn([owl_of(reallogs / "semrec" / run) for run in SEMREC_RUNS], directory, weights="closed-form")
    # a run that is in the folder twice (-raw) is learned once
    assert len(summary.learned) == len({run.removesuffix("-raw") for run in SEMREC_RUNS})
    return RobotMemory(directory), summary.learned


def goal_outcomes(path):
    """(goal pattern, annotated parameters, failure) of every GOAL-ACHIEVE,
    read with rdflib: failures per log format §5.6 (emitter up to the topmost
    catcher), annotations from the dropped contexts below the goal."""
    context, parent, goal, emitted, caught, labels, literals, listed = {}, {}, {}, {}, {}, {}, {}, {}
    for s, p, o in owl_triples(path):
        s, p = local_name(str(s)), local_name(str(p))
        if p == "taskContext":
            context[s] = str(o)
        elif p == "subAction":
            parent[local_name(str(o))] = s
        elif p == "goalContext":
            goal[s] = " ".join(str(o).replace("(", " ").replace(")", " ").split())
        elif p == "eventFailure":
            emitted[s] = local_name(str(o))
        elif p == "caughtFailure":
            caught.setdefault(s, set()).add(local_name(str(o)).split("_failure_")[0])
        elif p == "label":
            labels.setdefault(s, []).append(str(o))
        elif p == "annotatedParameterType":
            listed.setdefault(s, set()).add(str(o))
        elif isinstance(o, Literal):
            literals.setdefault(s, []).append((p, str(o)))

    def path_up(task):
        while task in context:
            yield task
            task = parent.get(task)

    failure = {}
    for emitter, individual in emitted.items():
        path = list(path_up(emitter))
        catchers = [i for i, t in enumerate(path) if emitter in caught.get(t, ())]
        for t in path[: max(catchers, default=0)]:
            failure.setdefault(t, min(labels[individual]))
    dropped = {t for t, c in context.items() if c.upper() in DEFAULT_DROPPED_CONTEXTS}
    annotations = {}
    for task in context:
        found = [(k, v) for k, v in literals.get(task, ()) if k in listed.get(task, ()) and not k.startswith("_")]
        if found:
            kept = next((t for t in path_up(task) if t not in dropped), None)  # the task or its kept ancestor
            annotations.setdefault(kept, []).append(tuple(sorted(set(found))))
    for task, pattern in goal.items():
        for found in annotations.get(task, ()):
            yield pattern, found, failure.get(task, NO_FAILURE)


def test_success_of_a_real_task_follows_the_owl_counts(real_memory):
    memory, learned = real_memory
    outcomes = [o for owl in learned for o in goal_outcomes(owl)]
    by_type = {}
    for pattern, found, failure in outcomes:
        for key, value in found:
            if key == "OBJECT-TYPE":
                by_type.setdefault((pattern, value), []).append((found, failure))
    mixed = {k: v for k, v in by_type.items() if len({f == NO_FAILURE for _, f in v}) == 2}
    assert mixed, "the real runs hold a goal whose object type both succeeded and failed"
    counts, c = memory.memory.task_counts, memory.memory.constant
    keys = {k for f in counts for k, _ in f.properties}
    values = {v for f in counts for _, v in f.properties}
    for (pattern, object_type), instances in sorted(mixed.items()):
        named = ("object.OBJECT-TYPE", normalise_text(object_type))
        pairs = Counter(
            (failure, (f"object.{k}", normalise_text(v)))
            for found, failure in instances
            for k, v in found
            if (k, v) != ("OBJECT-TYPE", object_type)
        )
        failures = {f.failure for f in counts}
        totals = {
            failure: sum(
                math.exp(c) * pairs[(failure, (k, v))] if pairs[(failure, (k, v))] else 1.0
                for k in keys - {named[0]}
                for v in values
            )
            for failure in failures
        }
        expected = totals[NO_FAILURE] / sum(totals.values())
        estimate = memory.success_probability(
            "ACHIEVE", pattern, {ANNOTATION_KEY: Designator("object", (("OBJECT-TYPE", object_type),))}
        )
        assert estimate.experience and 0 < estimate.success < 1
        assert estimate.success == pytest.approx(expected, abs=1e-9), (pattern, object_type)
        successes = sum(f == NO_FAILURE for _, f in instances)
        assert estimate.success == pytest.approx(successes / len(instances), abs=0.05)


def test_backoff_estimates_order_real_types_by_their_outcomes_and_bin_real_numbers(reallogs, real_memory, tmp_path):
    """The default weights on the same runs: where a goal's object types both
    succeeded and failed, the estimates are strictly between 0 and 1, with
    experience, and rank the types as their shares of successes do; the
    numeric annotations of kd-robohow-pnp0 (DISTANCE-2D, ANGLE-DIFFERENCE-2D)
    are binned."""
    _, learned = real_memory
    learn([owl_of(reallogs / "semrec" / run) for run in SEMREC_RUNS], tmp_path / "memory")
    memory = RobotMemory(tmp_path / "memory")
    assert {"object.DISTANCE-2D", "object.ANGLE-DIFFERENCE-2D"} <= set(memory.memory.bins.cuts)
    by_type: dict = {}
    for pattern, found, failure in (o for owl in learned for o in goal_outcomes(owl)):
        for key, value in found:
            if key == "OBJECT-TYPE":
                by_type.setdefault(pattern, {}).setdefault(value, []).append(failure == NO_FAILURE)
    compared = 0
    for pattern, types in sorted(by_type.items()):
        shares, estimates = {}, {}
        for object_type, oks in types.items():
            estimate = memory.success_probability(
                "ACHIEVE", pattern, {ANNOTATION_KEY: Designator("object", (("OBJECT-TYPE", object_type),))}
            )
            assert estimate.experience and 0 < estimate.success < 1, (pattern, object_type)
            shares[object_type], estimates[object_type] = sum(oks) / len(oks), estimate.success
        for a in shares:
            for b in shares:
                if shares[a] > shares[b]:
                    assert estimates[a] > estimates[b], (pattern, a, b)
                    compared += 1
    assert compared >= 1
