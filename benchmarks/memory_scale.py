"""Cost of a growing memory: open, success, completion, disk and memory.

    .venv/bin/python benchmarks/memory_scale.py [--sizes 10000,100000,1000000]
                     [--whole-up-to 100000] [--timeout 900]

Memories of about 10,000, 100,000 and 1,000,000 formulas are generated the
way the performance review measured them (four tasks, goal patterns and parameters; 120
object types, 30 places, 40 location names, five failure labels; every pair
of a designator's four properties; those values give at most about 157,000
formulas, so a size of k x 100,000 has k times as many types and places),
written once per size into ``out/bench-scale``.  Each path runs in its own process: the *whole MLN*
(``RobotMemory(indexed=False)``, the path before the formula index; only up
to ``--whole-up-to`` formulas), the *built* index
(:mod:`queries.formula_index`, built from memory.json on opening,
``saved_index=False``) and the *saved* one (:mod:`queries.saved_index`, read
from the generation's ``formulas.sqlite``; the default).  Per process:
importing pracmln and FastExact (the first memory a process opens pays it),
opening the memory, the first
success query (the whole path parses and materialises its MLN there), the
median of 20 success queries about different designators, one completion of
``(an object (type T..))`` up to its first candidate (median of 3), and the
process's peak resident memory; per memory, the size of its generation on
disk.  The targets for the default (saved) path: open <= 0.5 s at 100,000
formulas and <= 2 s at 1,000,000; success <= 5 ms; completion <= 0.1 s at
100,000 (<= 0.3 s at 1,000,000).  A path that exceeds ``--timeout`` is
reported as such.
"""

from __future__ import annotations

import argparse
import json
import random
import resource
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
    scale = max(1, formulas // 100_000)  # 16 contexts x ~9,800 pairs of 120 x 30 x 40 values hold ~157,000
    types = [f"T{i}" for i in range(120 * scale)]
    places = [f"P{i}" for i in range(30 * scale)]
    memory = Memory(directory)
    memory.dropped_contexts = ()
    memory.task_counts, memory.taskless_counts = Counter(), Counter()
    while len(memory.task_counts) < formulas:
        name, pattern, parameter = rng.choice(TASKS)
        properties = [
            ("object.TYPE", rng.choice(types)),
            ("object.AT::location.ON", rng.choice(places)),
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


#: the paths measured: RobotMemory's options
PATHS = {"whole": {"indexed": False}, "built": {"saved_index": False}, "saved": {}}
#: every question is inferred: none is answered from the answers kept
UNCACHED = {"cached_answers": 0}


def worker(directory: str, path: str) -> None:
    """Child process: time importing pracmln, opening, success queries and a completion."""
    start = time.perf_counter()
    import pracmln_fastexact  # noqa: F401  (what opening the first memory of a process imports)

    imported = time.perf_counter() - start
    from queries import RobotMemory
    from queries.notation import parse_designator

    rng = random.Random(1)
    start = time.perf_counter()
    memory = RobotMemory(directory, **PATHS[path], **UNCACHED).prepare()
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
        "import": imported,
        "open": opened,
        "first": first,
        "success": statistics.median(successes),
        "complete": statistics.median(completions),
        "peak MB": peak_resident_mb(),
    }
    print(json.dumps(result))


def peak_resident_mb() -> float:
    """The process's peak resident memory since it was started (``VmHWM``).

    Not ``getrusage``'s ``ru_maxrss``: Linux keeps that across ``execve``, so a
    child started by a parent holding a memory of a million formulas would
    report the parent's size.
    """
    status = Path("/proc/self/status")
    if status.exists():
        for line in status.read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def measure(directory: Path, path: str, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--worker", path, "--memory", str(directory)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"note": f"over {timeout:.0f} s"}
    if done.returncode != 0:
        return {"note": (done.stderr.strip().splitlines() or ["failed"])[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def _cell(result: dict, key: str) -> str:
    if key not in result:
        return result["note"]
    return f"{result[key]:,.0f}" if key == "peak MB" else f"{result[key]:.3f}"


def disk_size(directory: Path) -> int:
    """Bytes of the memory's current generation (the files a query may read)."""
    return sum(f.stat().st_size for f in (directory / "current").resolve().rglob("*") if f.is_file())


#: the targets for the indexed path: size -> (open, success, completion) in seconds
TARGETS = {100_000: (0.5, 0.005, 0.1), 1_000_000: (2.0, 0.005, 0.3)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,100000,1000000", help="formula counts, comma-separated")
    parser.add_argument("--whole-up-to", type=int, default=100_000, help="largest size the whole-MLN path runs at")
    parser.add_argument("--timeout", type=float, default=900, help="seconds per process")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-scale", help="where the memories go")
    parser.add_argument("--worker", choices=tuple(PATHS), help=argparse.SUPPRESS)
    parser.add_argument("--memory", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args.memory, args.worker)
        return 0
    from memory_builder import Memory
    from memory_builder.formula_store import FORMULA_STORE_FILE

    keys = ("import", "open", "first", "success", "complete", "peak MB")
    print(f"{'formulas':>9} {'path':>8} " + " ".join(f"{k if k == 'peak MB' else k + ' s':>12}" for k in keys))
    verdicts = []
    for size in (int(s) for s in args.sizes.split(",")):
        directory = args.out / f"memory-{size}"
        if not (directory / "memory.json").exists():
            start = time.perf_counter()
            generate(directory, size)
            print(f"  (generated {directory} in {time.perf_counter() - start:.1f} s)", flush=True)
        memory = Memory.open(directory)
        if not (memory.generation / FORMULA_STORE_FILE).exists():  # generated before the store: save again
            with Memory.lock(directory):
                memory.save()
        formulas = memory.formula_count
        del memory
        print(f"{formulas:>9} {'disk':>8} {disk_size(directory) / 1e6:>11,.1f} MB", flush=True)
        results = {}
        for path in PATHS if size <= args.whole_up_to else ("built", "saved"):
            results[path] = r = measure(directory, path, args.timeout)
            print(f"{formulas:>9} {path:>8} " + " ".join(f"{_cell(r, k):>12}" for k in keys), flush=True)
        fast = results["saved"]
        for slower in ("whole", "built"):
            other = results.get(slower, {})
            if all(k in other and k in fast for k in keys[:5]):
                ratios = " ".join(f"{other[k] / fast[k]:>11.1f}x" for k in keys[:5])
                print(f"{'':>9} {slower[:5] + '/saved':>8} {ratios}")
        if size in TARGETS and "open" in fast:
            for key, target in zip(("open", "success", "complete"), TARGETS[size]):
                verdict = "met" if fast[key] <= target else "MISSED"
                verdicts.append(f"{formulas} formulas, saved, {key} <= {target:g} s: {verdict} ({fast[key]:.3f} s)")
    for verdict in verdicts:
        print(f"  target at {verdict}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
