"""A long load test of the query service: memory and latency over minutes; run on demand:

    .venv/bin/python benchmarks/service_soak.py [--memory DIR] [--minutes 10] [--clients 16] [--completions 0.1]

``robot-memory serve`` on a loopback port answers ``--clients`` threads, each
with its own kept-alive connection, asking without pause for ``--minutes``:
the success of an object of each type the memory knows, in turn, and a
completion (the first two candidates) for the share ``--completions`` of the
questions; each designator with a property of a value never seen
(``service.new_question``), so that every question is inferred and the
answers each worker keeps fill up to their bound, as under the most varied
load.  Every 10 s the service's resident memory is sampled.  Printed:
RSS at the start, at the end and its largest, the growth (target: at most
+50 MB), the number of questions and errors, the throughput, and p50 and p99
of each kind of question over the whole run and over its last minute.
Without ``--memory`` the simulation's training memory is used, as in
``benchmarks/service.py``.
"""

from __future__ import annotations

import argparse
import itertools
import random
import sys
import threading
import time
from pathlib import Path

import psutil
from completion import GOAL, PARAMETER, ROOT, TASK, simulated_memory
from service import designators, new_question, percentiles, start_service

sys.path.insert(0, str(ROOT))

SAMPLE_SECONDS = 10.0
TARGET_GROWTH_MB = 50


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory", type=Path, help="a learned memory (default: the simulation's)")
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--clients", type=int, default=16)
    parser.add_argument("--completions", type=float, default=0.1, help="share of the questions that are completions")
    args = parser.parse_args()
    memory_dir = args.memory or simulated_memory(ROOT / "out" / "bench-completion")

    from queries.client import MemoryClient, ServiceError

    objects = designators(memory_dir)
    process, url = start_service(memory_dir)
    server = psutil.Process(process.pid)
    done = threading.Event()
    lock = threading.Lock()
    answered: list[tuple[float, str, float]] = []  # (when, kind, seconds)
    errors: list[str] = []

    serials = itertools.count()

    def client_loop(seed: int) -> None:
        rng, client = random.Random(seed), MemoryClient(url)
        while not done.is_set():
            designator = new_question(rng.choice(objects), next(serials))
            kind = "completion" if rng.random() < args.completions else "success"
            start = time.perf_counter()
            try:
                if kind == "success":
                    client.success(TASK, GOAL, {PARAMETER: designator})
                else:
                    client.complete(PARAMETER, designator, TASK, GOAL, 2)
            except (ServiceError, OSError) as exc:
                with lock:
                    errors.append(f"{kind}: {exc}")
                continue
            with lock:
                answered.append((time.monotonic(), kind, time.perf_counter() - start))

    try:
        MemoryClient(url).success(TASK, GOAL, {PARAMETER: objects[0]})  # caches built, as for any plan
        samples = [(0.0, server.memory_info().rss)]
        threads = [threading.Thread(target=client_loop, args=(i,), daemon=True) for i in range(args.clients)]
        began = time.monotonic()
        for thread in threads:
            thread.start()
        end = began + args.minutes * 60
        while time.monotonic() < end:
            time.sleep(min(SAMPLE_SECONDS, max(end - time.monotonic(), 0)))
            samples.append((time.monotonic() - began, server.memory_info().rss))
            print(
                f"  {samples[-1][0]:6.0f} s: RSS {samples[-1][1] / 2**20:7.1f} MB, {len(answered)} answers", flush=True
            )
        done.set()
        for thread in threads:
            thread.join(timeout=60)
        elapsed = time.monotonic() - began
    finally:
        process.terminate()
        process.wait(30)
    rss = [r / 2**20 for _, r in samples]
    growth = rss[-1] - rss[0]
    print(f"{args.clients} clients for {elapsed / 60:.1f} min on {memory_dir}")
    print(
        f"RSS: start {rss[0]:.1f} MB, end {rss[-1]:.1f} MB, largest {max(rss):.1f} MB; growth {growth:+.1f} MB "
        f"(target <= +{TARGET_GROWTH_MB} MB: {'met' if growth <= TARGET_GROWTH_MB else 'MISSED'})"
    )
    print(
        f"{len(answered)} answers ({len(answered) / elapsed:.0f}/s), {len(errors)} errors"
        + (f"; first: {errors[0]}" if errors else "")
    )
    last_minute = time.monotonic() - 60
    for kind in ("success", "completion"):
        times = [s for _, k, s in answered if k == kind]
        recent = [s for t, k, s in answered if k == kind and t >= last_minute]
        if len(times) >= 2 and len(recent) >= 2:
            (p50, p99), (r50, r99) = percentiles(times), percentiles(recent)
            print(f"{kind:<11} p50 {p50:7.1f} ms, p99 {p99:7.1f} ms; last minute p50 {r50:7.1f} ms, p99 {r99:7.1f} ms")
    return 0


if __name__ == "__main__":
    sys.exit(main())
