"""Latency and throughput of the query service; run on demand:

    .venv/bin/python benchmarks/service.py [--memory DIR] [--requests 200] [--clients 8] [--cli-repeat 5]

Without ``--memory`` the memory of the simulation's training phase is used
(learned once into ``out/bench-completion``, as ``benchmarks/completion.py``
does).  The questions are the plan's: the success of ``ACHIEVE``/``LOC ?OBJ
?LOC`` for an object designator of each type the memory knows, in turn, and
one completion of ``(an object (type ...))`` to its first candidate.  Each is
timed in process (``queries.json_api`` on a ``RobotMemory``), through the
service (``robot-memory serve`` on a loopback port, ``MemoryClient`` with a
kept-alive connection) and through the command line (``robot-memory success
--json``, a process per question: the only door before the service); p50 and
p99 of each, then the throughput of one client and of ``--clients``
concurrent clients.  Target: success p50 <= 10 ms through the service.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

from completion import DESIGNATOR, GOAL, PARAMETER, ROOT, TASK, simulated_memory

sys.path.insert(0, str(ROOT))
SCRIPT = Path(sys.executable).with_name("robot-memory")


def percentiles(seconds: list[float]) -> tuple[float, float]:
    """(p50, p99) in milliseconds."""
    cuts = statistics.quantiles(seconds, n=100, method="inclusive")
    return statistics.median(seconds) * 1e3, cuts[98] * 1e3


def timed(ask, questions: list, requests: int) -> list[float]:
    times = []
    for i in range(requests):
        start = time.perf_counter()
        ask(questions[i % len(questions)])
        times.append(time.perf_counter() - start)
    return times


def designators(memory_dir: Path) -> list[str]:
    """An object designator per type the memory learned for the task."""
    from memory_builder import Memory

    types = sorted(
        {
            v
            for f in Memory.open(memory_dir).task_counts
            if f.name == TASK
            for k, v in f.properties
            if k == "object.TYPE"
        }
    )
    return [f"(an object (type {t}))" for t in types] or [DESIGNATOR]


def start_service(memory_dir: Path) -> tuple[subprocess.Popen, str]:
    command = [str(SCRIPT), "serve", "--memory", str(memory_dir), "--port", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    line = process.stdout.readline() if process.stdout else ""
    if " on http://" not in line:
        process.kill()
        raise SystemExit(f"robot-memory serve did not start: {line!r}")
    return process, line.split(" on ")[1].split()[0]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory", type=Path, help="a learned memory (default: the simulation's)")
    parser.add_argument("--requests", type=int, default=200, help="questions per measurement")
    parser.add_argument("--clients", type=int, default=8, help="concurrent clients for the throughput")
    parser.add_argument("--cli-repeat", type=int, default=5, help="command-line calls per question")
    args = parser.parse_args()
    memory_dir = args.memory or simulated_memory(ROOT / "out" / "bench-completion")

    from queries import RobotMemory, json_api
    from queries.client import MemoryClient

    objects = designators(memory_dir)
    memory = RobotMemory(memory_dir).prepare()
    print(f"memory {memory_dir}: {memory.memory.formula_count} formulas; {len(objects)} designators in turn")
    rows = {}
    success = {"in process": lambda d: json_api.success(memory, TASK, GOAL, {PARAMETER: d})}
    complete = {"in process": lambda d: json_api.complete(memory, PARAMETER, d, TASK, GOAL, 1)}
    process, url = start_service(memory_dir)
    try:
        client = MemoryClient(url)
        success["service"] = lambda d: client.success(TASK, GOAL, {PARAMETER: d})
        complete["service"] = lambda d: client.complete(PARAMETER, d, TASK, GOAL, 1)
        for name, ask in success.items():
            ask(objects[0])  # the first question builds caches; every plan pays it once
            rows[("success", name)] = percentiles(timed(ask, objects, args.requests))
        for name, ask in complete.items():
            ask(objects[0])
            rows[("completion", name)] = percentiles(timed(ask, objects, max(args.requests // 10, 5)))
        for question, command in (
            ("success", ["success", "--parameter", f"{PARAMETER}={DESIGNATOR}"]),
            ("completion", ["complete", "--parameter", f"{PARAMETER}={DESIGNATOR}", "--max", "1"]),
        ):
            argv = [str(SCRIPT), *command, "--memory", str(memory_dir), "--task", TASK, "--goal", GOAL, "--json"]
            times = timed(lambda argv: subprocess.run(argv, capture_output=True, check=True), [argv], args.cli_repeat)
            rows[(question, "command line")] = percentiles(times)

        def throughput(clients: int) -> float:
            per_client = args.requests // clients or 1
            own = [MemoryClient(url) for _ in range(clients)]

            def run(c: MemoryClient) -> None:
                timed(lambda d: c.success(TASK, GOAL, {PARAMETER: d}), objects, per_client)

            threads = [threading.Thread(target=run, args=(c,)) for c in own]
            start = time.perf_counter()
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            return per_client * clients / (time.perf_counter() - start)

        one, many = throughput(1), throughput(args.clients)
        answer = client.success(TASK, GOAL, {PARAMETER: DESIGNATOR})
    finally:
        process.terminate()
        process.wait(30)
    print(f"{'question':<11} {'path':<13} {'p50 ms':>9} {'p99 ms':>9}")
    for (question, path), (p50, p99) in rows.items():
        print(f"{question:<11} {path:<13} {p50:>9.2f} {p99:>9.2f}")
    for question in ("success", "completion"):
        cli, service = rows[(question, "command line")][0], rows[(question, "service")][0]
        inproc = rows[(question, "in process")][0]
        overhead = service - inproc
        print(f"  {question}: command line / service = {cli / service:.0f}x; service - in process = {overhead:.2f} ms")
    print(f"throughput (success): 1 client {one:.0f}/s, {args.clients} clients {many:.0f}/s ({many / one:.2f}x)")
    print(f"  P(success) of {DESIGNATOR}: {json.dumps(answer['success'])} (experience: {answer['experience']})")
    p50 = rows[("success", "service")][0]
    print(f"  target success p50 <= 10 ms through the service: {'met' if p50 <= 10 else 'MISSED'} ({p50:.2f} ms)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
