"""Cost of fitted weights as a memory grows; run on demand:

    .venv/bin/python benchmarks/calibration.py [--sizes 10,100,1000,10000] [--tasks-per-episode 40]
                                               [--weights closed-form,calibrated,backoff] [--repeats 5]

Memories of 10 to 10,000 generated episodes (each ``--tasks-per-episode``
grasps of an object designator with a type of 120, a place of 30, a location
name of 40 and a pose; success depends on type and place, with three failure
labels), made from examples directly (reading OWL is
``benchmarks/learning.py``'s).  Per size and weight mode, adding one more
episode (median of ``--repeats``): the in-memory update, the refit of the goals
it touches (:func:`memory_builder.calibration.fit`, warm-started;
:func:`memory_builder.backoff.fit`, from a cold start), writing the files;
beside it the baseline, fitting all episodes at once from zero, and the
largest difference between the weights of the two ways (calibrated: the
documented tolerance is 1e-7; back-off: they are equal).  The closed form,
which fits nothing, is the yardstick.
"""

from __future__ import annotations

import argparse
import random
import sys
import tempfile
import time
from collections import Counter
from itertools import combinations
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from memory_builder.memory import FITTED, WEIGHT_MODES, EpisodeRecord, Memory  # noqa: E402
from memory_builder.mln_design import TasklessFormula  # noqa: E402
from memory_builder.training import EpisodeCounts, Example, counts_of_examples  # noqa: E402

GOAL = ("ACHIEVE", "OBJECT-IN-HAND ?OBJ")
TYPES = [f"TYPE-{i}" for i in range(120)]
PLACES = [f"Place{i}" for i in range(30)]
NAMES = [f"name_{i}" for i in range(40)]
FAILURES = ["CRAM-PLAN-FAILURES:MANIPULATION-FAILED", "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE", "DROPPED"]


def episode(seed: int, tasks: int) -> EpisodeCounts:
    """The counts of one generated episode."""
    rng = random.Random(seed)
    examples: Counter = Counter()
    for _ in range(tasks):
        kind, place = rng.randrange(len(TYPES)), rng.randrange(len(PLACES))
        success = (kind * 7 + place * 13) % 10 / 10 * 0.6 + 0.3  # a success rate per (type, place)
        failure = " " if rng.random() < success else FAILURES[(kind + place) % 3]
        properties = [
            ("object.TYPE", TYPES[kind]),
            ("object.AT::location.ON", PLACES[place]),
            ("object.AT::location.NAME", NAMES[rng.randrange(len(NAMES))]),
            ("object.POSE", "<hard coded pose>"),
        ]
        features = tuple(sorted(("?OBJ", TasklessFormula(*sorted(p))) for p in combinations(properties, 2)))
        examples[Example(*GOAL, failure, features)] += 1
    return counts_of_examples(examples)


def record(name: str) -> EpisodeRecord:
    return EpisodeRecord(name, name, 1, 1, 1, 0)


def grown(directory: Path, weights: str, episodes: list[EpisodeCounts]) -> Memory:
    memory = Memory(directory)
    memory.set_weights(weights)
    for i, counts in enumerate(episodes):
        memory.add_episode(record(f"{i:064x}"), counts)
    memory.fit()
    return memory


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10,100,1000,10000")
    parser.add_argument("--tasks-per-episode", type=int, default=40)
    parser.add_argument("--weights", default=",".join(WEIGHT_MODES), help="weight modes (comma-separated)")
    parser.add_argument("--repeats", type=int, default=5, help="episodes added per size and mode (median)")
    args = parser.parse_args()
    modes = args.weights.split(",")
    print(f"adding one episode to a memory of N episodes (median of {args.repeats})")
    with tempfile.TemporaryDirectory() as tmp:
        for size in (int(s) for s in args.sizes.split(",")):
            episodes = [episode(i, args.tasks_per_episode) for i in range(size)]
            extra = [episode(100_000 + size + r, args.tasks_per_episode) for r in range(args.repeats)]
            for weights in modes:
                memory = grown(Path(tmp) / f"{weights}-{size}", weights, episodes)
                times: dict[str, list[float]] = {"update": [], "fit": [], "save": []}
                for r, counts in enumerate(extra):
                    t0 = time.perf_counter()
                    memory.add_episode(record(f"extra-{r}"), counts)
                    t1 = time.perf_counter()
                    memory.fit()
                    t2 = time.perf_counter()
                    memory.save()
                    t3 = time.perf_counter()
                    for name, seconds in zip(times, (t1 - t0, t2 - t1, t3 - t2)):
                        times[name].append(seconds)
                update, fit, save = (sorted(v)[len(v) // 2] * 1e3 for v in times.values())
                line = (
                    f"  N = {size:5d} ({memory.stats()['tasks'] or size * args.tasks_per_episode} tasks), "
                    f"{weights:11s}: update {update:6.2f} ms, fit {fit:9.1f} ms, write {save:8.1f} ms, "
                    f"{memory.formula_count} formulas"
                )
                if weights in FITTED:
                    start = time.perf_counter()
                    batch = grown(Path(tmp) / f"batch-{weights}-{size}", weights, episodes + extra)
                    seconds = (time.perf_counter() - start) * 1e3
                    a, b = memory.task_mln.formula_weights(), batch.task_mln.formula_weights()
                    difference = max(abs(a[f] - b[f]) for f in a) if a.keys() == b.keys() else float("inf")
                    line += (
                        f"\n      baseline, all {size + len(extra)} episodes fitted at once: {seconds:9.1f} ms "
                        f"(adding one is {seconds / fit:.1f}x faster); largest weight difference {difference:.1e}"
                    )
                print(line, flush=True)
                del memory


if __name__ == "__main__":
    main()
