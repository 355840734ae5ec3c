"""Resident memory of a process that asks a memory many questions; run on demand:

    .venv/bin/python benchmarks/query_memory.py [--memory DIR] [--queries 100000]

A long-running plan (or the service) asks success questions without end.
This asks ``--queries`` of them in one process, an object of each type the
memory knows in turn, each inferred (``cached_answers=0``: the answers a
memory keeps are bounded by their number, as
``tests/queries/test_answer_cache.py`` checks), and prints the resident
memory every tenth of the run, the growth from the first sample (target: at
most +50 MB over 100,000 queries) and the time per question at the start and
at the end (FastExact must not get slower for keeping memory flat).  Without
``--memory`` the simulation's training memory is used, as in
``benchmarks/service.py``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import psutil
from completion import GOAL, PARAMETER, ROOT, TASK, simulated_memory
from service import designators

sys.path.insert(0, str(ROOT))

TARGET_GROWTH_MB = 50


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory", type=Path, help="a learned memory (default: the simulation's)")
    parser.add_argument("--queries", type=int, default=100_000)
    args = parser.parse_args()
    memory_dir = args.memory or simulated_memory(ROOT / "out" / "bench-completion")

    from queries import RobotMemory, parse_designator

    memory = RobotMemory(memory_dir, cached_answers=0)  # every question inferred: the answers kept are bounded apart
    objects = [parse_designator(text) for text in designators(memory_dir)]
    process = psutil.Process()
    step = max(1, args.queries // 10)
    first_rss = None
    rates = []
    start = time.perf_counter()
    for i in range(args.queries):
        memory.success_probability(TASK, GOAL, {PARAMETER: objects[i % len(objects)]})
        if (i + 1) % step == 0:
            elapsed = time.perf_counter() - start
            rss = process.memory_info().rss / 2**20
            first_rss = rss if first_rss is None else first_rss
            rates.append(elapsed / step)
            print(f"{i + 1:8d} queries: RSS {rss:7.1f} MB, {1000 * elapsed / step:.2f} ms per question")
            start = time.perf_counter()
    growth = process.memory_info().rss / 2**20 - (first_rss or 0)
    verdict = "met" if growth <= TARGET_GROWTH_MB else "MISSED"
    print(f"growth after the first sample: {growth:+.1f} MB (target <= +{TARGET_GROWTH_MB} MB: {verdict})")
    print(f"time per question, last sample / first: {rates[-1] / rates[0]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
