"""Latency and throughput of the query service; run on demand:

    .venv/bin/python benchmarks/service.py [--memory DIR] [--requests 200] [--clients 16] [--cli-repeat 5]
                                           [--workers N] [--seconds 20]

Without ``--memory`` the memory of the simulation's training phase is used
(learned once into ``out/bench-completion``, as ``benchmarks/completion.py``
does).  The questions are the plan's: the success of ``ACHIEVE``/``LOC ?OBJ
?LOC`` for an object designator of each type the memory knows, in turn, and
one completion of ``(an object (type ...))`` to its first candidate, each
designator with a property of a value never seen (``(serial s17)``: the same
answer, but a question never asked, so that each is inferred and none is
answered from the answers a memory keeps).  Each is timed in process
(``queries.json_api`` on a ``RobotMemory``), through the service
(``robot-memory serve`` on a loopback port, ``MemoryClient`` with a
kept-alive connection) and through the command line (``robot-memory success
--json``, a process per question: the only door before the service); p50 and
p99 of each, then the throughput of one client and of ``--clients``
concurrent clients.  Target: success p50 <= 10 ms through the service.

Then the service on every core: ``--clients`` clients, each with its own
kept-alive connection, ask successes (the designators in turn, as a plan
asks them again: answered from the answers a memory keeps after the first
round), then successes that are all new (each designator with a property of
a value never seen, which changes no answer but makes every question one to
infer), then completions, for ``--seconds`` each, of ``robot-memory serve --workers 1`` and of
``--workers N`` (default: one per core), one after the other on the same
memory; throughput, p50 and p99 of each, and the ratio.  Targets on 2 cores:
throughput >= 1.8x one worker's, and success p99 <= 50 ms under 16 clients.
The clients run in this process (threads) on the same cores.
"""

from __future__ import annotations

import argparse
import itertools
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


def new_question(designator: str, n: int) -> str:
    """The designator with a property of a value never seen: the same answer, but a question never asked."""
    return f"{designator[:-1]} (serial s{n}))"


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


def start_service(memory_dir: Path, workers: int = 1) -> tuple[subprocess.Popen, str]:
    command = [str(SCRIPT), "serve", "--memory", str(memory_dir), "--port", "0", "--workers", str(workers)]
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
    parser.add_argument("--clients", type=int, default=16, help="concurrent clients for the throughput")
    parser.add_argument("--cli-repeat", type=int, default=5, help="command-line calls per question")
    parser.add_argument("--workers", type=int, default=0, help="workers to compare with one (default: one per core)")
    parser.add_argument("--seconds", type=float, default=20.0, help="seconds of load per question and worker count")
    args = parser.parse_args()
    memory_dir = args.memory or simulated_memory(ROOT / "out" / "bench-completion")

    from queries import RobotMemory, json_api
    from queries.client import MemoryClient

    objects = designators(memory_dir)
    # every question of the latencies and the throughput is new: each is inferred (none answered from those kept)
    serials = itertools.count()

    def fresh(count: int) -> list[str]:
        return [new_question(objects[i % len(objects)], next(serials)) for i in range(count)]

    memory = RobotMemory(memory_dir).prepare()
    print(f"memory {memory_dir}: {memory.formula_count} formulas; {len(objects)} designators in turn")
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
            rows[("success", name)] = percentiles(timed(ask, fresh(args.requests), args.requests))
        for name, ask in complete.items():
            ask(objects[0])
            count = max(args.requests // 10, 5)
            rows[("completion", name)] = percentiles(timed(ask, fresh(count), count))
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

            def run(c: MemoryClient, questions: list[str]) -> None:
                timed(lambda d: c.success(TASK, GOAL, {PARAMETER: d}), questions, per_client)

            threads = [threading.Thread(target=run, args=(c, fresh(per_client))) for c in own]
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
    workers(memory_dir, objects, args)
    return 0


#: what the clients ask under load: the designators in turn (a plan asks them again; after the first
#: round each worker has their answers), each with a new property (inferred every time), completions
QUESTIONS = ("success", "new success", "completion")


def under_load(url: str, ask_name: str, objects: list[str], clients: int, seconds: float) -> tuple[float, float, float]:
    """(answers per second, p50 ms, p99 ms) of ``clients`` threads asking for ``seconds``."""
    from queries.client import MemoryClient

    def ask(c: MemoryClient, d: str) -> None:
        if ask_name == "success":
            c.success(TASK, GOAL, {PARAMETER: d})
        elif ask_name == "new success":
            c.success(TASK, GOAL, {PARAMETER: new_question(d, next(serials))})
        else:
            c.complete(PARAMETER, d, TASK, GOAL, 1)

    serials = itertools.count()

    times: list[list[float]] = [[] for _ in range(clients)]
    stop = time.perf_counter() + seconds

    def run(i: int) -> None:
        c = MemoryClient(url)
        ask(c, objects[0])  # the connection and the worker's caches, before the clock
        k = i
        while time.perf_counter() < stop:
            start = time.perf_counter()
            ask(c, objects[k % len(objects)])
            times[i].append(time.perf_counter() - start)
            k += 1

    threads = [threading.Thread(target=run, args=(i,)) for i in range(clients)]
    begin = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    elapsed = time.perf_counter() - begin
    flat = [t for each in times for t in each]
    p50, p99 = percentiles(flat)
    return len(flat) / elapsed, p50, p99


def workers(memory_dir: Path, objects: list[str], args: argparse.Namespace) -> None:
    """One worker against N, under ``args.clients`` clients (module docstring)."""
    from memory_builder.machine import usable_cores

    n = args.workers or usable_cores()
    results = {}
    for count in (1, n):
        process, url = start_service(memory_dir, count)
        try:
            time.sleep(1.0)  # every worker up
            for question in QUESTIONS:
                results[(question, count)] = under_load(url, question, objects, args.clients, args.seconds)
        finally:
            process.terminate()
            process.wait(30)
    print(f"under {args.clients} clients, {args.seconds:g} s each:")
    print(f"{'question':<12} {'workers':>7} {'answers/s':>10} {'p50 ms':>9} {'p99 ms':>9}")
    for (question, count), (rate, p50, p99) in results.items():
        print(f"{question:<12} {count:>7} {rate:>10.1f} {p50:>9.2f} {p99:>9.2f}")
    for question in QUESTIONS:
        ratio = results[(question, n)][0] / results[(question, 1)][0]
        print(f"  {question}: {n} workers / 1 worker = {ratio:.2f}x throughput (target >= 1.8x on 2 cores)")
    for question in ("success", "new success"):
        p99 = results[(question, n)][2]
        verdict = "met" if p99 <= 50 else "MISSED"
        print(f"  target {question} p99 <= 50 ms under {args.clients} clients: {verdict} ({p99:.1f} ms)")


if __name__ == "__main__":
    sys.exit(main())
