"""Cost of a growing memory: open, success, completion.

    .venv/bin/python benchmarks/memory_scale.py [--sizes 1000,10000,100000] [--timeout 900]

Memories of about 1,000, 10,000 and 100,000 formulas are generated the way
the issue measured them (four tasks, goal patterns and parameters; 120
object types, 30 places, 40 location names, five failure labels; every pair
of a designator's four properties), written once per size into
``out/bench-scale``.  Each path runs in its own process: the *whole MLN*
(``RobotMemory(indexed=False)``, the path before the formula index) and the *indexed*
one (:mod:`queries.formula_index`).  Per process: opening the memory, the
first success query (the whole path parses and materialises its MLN there),
the median of 20 success queries about different designators, and one
completion of ``(an object (type T..))`` up to its first candidate (median
of 3).  Targets at 100,000 formulas, indexed: open <= 2 s, success <= 20 ms,
completion <= 0.2 s.  A path that exceeds ``--timeout`` is reported as such.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import subprocess
import sys
import time
from collections import Counter
from itertools import combinations
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

TASKS = [
    ("ACHIEVE", "OBJECT-IN-HAND ?OBJ", "?OBJ"),
    ("PERCEIVE-OBJECT", "A ?OBJ-DESIG", "?OBJ-DESIG"),
    ("ACHIEVE", "LOC ?OBJ ?LOC", "?OBJ"),
    ("ACHIEVE", "LOC ?OBJ ?LOC", "?LOC"),
]
FAILURES = [" ", " ", " ", "OBJECT-NOT-FOUND", "MANIPULATION-POSE-UNREACHABLE"]
TYPES = [f"T{i}" for i in range(120)]
PLACES = [f"P{i}" for i in range(30)]
NAMES = [f"N{i}" for i in range(40)]


def generate(directory: Path, formulas: int, seed: int = 0) -> None:
    """A memory of about ``formulas`` task formulas (module docstring)."""
    from memory_builder.memory import Memory
    from memory_builder.mln_design import TaskFormula, TasklessFormula

    rng = random.Random(seed)
    memory = Memory(directory)
    memory.dropped_contexts = ()
    memory.task_counts, memory.taskless_counts = Counter(), Counter()
    while len(memory.task_counts) < formulas:
        name, pattern, parameter = rng.choice(TASKS)
        properties = [
            ("object.TYPE", rng.choice(TYPES)),
            ("object.AT::location.ON", rng.choice(PLACES)),
            ("object.AT::location.NAME", rng.choice(NAMES)),
            ("object.POSE", "<hard coded pose>"),
        ]
        failure = rng.choice(FAILURES)
        for pair in combinations(properties, 2):
            ordered = TasklessFormula(*sorted(pair))
            memory.task_counts[TaskFormula(name, failure, pattern, parameter, ordered)] += 1
            memory.taskless_counts[ordered] += 1
    with Memory.lock(directory):
        memory.save()


def worker(directory: str, indexed: bool) -> None:
    """Child process: time opening, success queries and a completion."""
    from queries import RobotMemory
    from queries.notation import parse_designator

    rng = random.Random(1)
    start = time.perf_counter()
    memory = RobotMemory(directory, indexed=indexed).prepare()
    opened = time.perf_counter() - start
    task, goal, parameter = TASKS[0]

    def success() -> float:
        designator = parse_designator(
            f'(an object (type {rng.choice(TYPES)}) (at (a location (on "{rng.choice(PLACES)}"))))'
        )
        start = time.perf_counter()
        memory.success_probability(task, goal, {parameter: designator})
        return time.perf_counter() - start

    first = success()
    successes = [success() for _ in range(20)]
    completions = []
    for _ in range(3):
        designator = parse_designator(f"(an object (type {rng.choice(TYPES)}))")
        start = time.perf_counter()
        next(memory.complete(designator, task, goal, parameter))
        completions.append(time.perf_counter() - start)
    result = {
        "open": opened,
        "first": first,
        "success": statistics.median(successes),
        "complete": statistics.median(completions),
    }
    print(json.dumps(result))


def measure(directory: Path, indexed: bool, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--worker", "indexed" if indexed else "whole", "--memory", str(directory)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"note": f"over {timeout:.0f} s"}
    if done.returncode != 0:
        return {"note": (done.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _cell(result: dict, key: str) -> str:
    return f"{result[key]:.3f}" if key in result else result["note"]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1000,10000,100000", help="formula counts, comma-separated")
    parser.add_argument("--timeout", type=float, default=900, help="seconds per process")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-scale", help="where the memories go")
    parser.add_argument("--worker", choices=("whole", "indexed"), help=argparse.SUPPRESS)
    parser.add_argument("--memory", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.memory, args.worker == "indexed")
        return 0
    from memory_builder import Memory

    keys = ("open", "first", "success", "complete")
    print(f"{'formulas':>9} {'path':>8} " + " ".join(f"{k + ' s':>12}" for k in keys))
    verdicts = []
    for size in (int(s) for s in args.sizes.split(",")):
        directory = args.out / f"memory-{size}"
        if not (directory / "memory.json").exists():
            start = time.perf_counter()
            generate(directory, size)
            print(f"  (generated {directory} in {time.perf_counter() - start:.1f} s)", flush=True)
        formulas = Memory.open(directory).formula_count
        results = {}
        for indexed in (False, True):
            results[indexed] = r = measure(directory, indexed, args.timeout)
            path = "indexed" if indexed else "whole"
            print(f"{formulas:>9} {path:>8} " + " ".join(f"{_cell(r, k):>12}" for k in keys), flush=True)
        whole, fast = results[False], results[True]
        if all(k in whole and k in fast for k in keys):
            print(f"{'':>9} {'ratio':>8} " + " ".join(f"{whole[k] / fast[k]:>11.1f}x" for k in keys))
        if size >= 100_000 and "open" in fast:
            for key, target in (("open", 2.0), ("success", 0.02), ("complete", 0.2)):
                verdicts.append(
                    f"{key} <= {target:g} s: {'met' if fast[key] <= target else 'MISSED'} ({fast[key]:.3f} s)"
                )
    for verdict in verdicts:
        print(f"  target at {formulas} formulas, indexed, {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
