"""Time of one designator completion, FastExact vs EnumerationAsk (issue: queries).

    .venv/bin/python benchmarks/completion.py [--memory DIR] [--repeat N] [--timeout S]

Without ``--memory`` the training phase of the simulation (``sim_eval``,
thesis section 7.1: 20 kitchens of 10 objects, seed 0) is run once into
``out/bench-completion`` and its memory is used.  The completion is the one
of the thesis's performance test (section 7.1.3): an object designator with
only ``(type ...)`` completed for ``ACHIEVE``/``LOC ?OBJ ?LOC`` up to the
first complete candidate.  Each method runs in its own process on the same
memory and designator, ``--repeat`` times (the best counts; the first, with
cold caches, is shown too); the memory is loaded before the clock starts.
Targets: 0.3 s or less per completion with FastExact, at least 20x faster
than EnumerationAsk (the thesis: 3 s vs 8 s).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASK, GOAL, PARAMETER = "ACHIEVE", "LOC ?OBJ ?LOC", "?OBJ"
DESIGNATOR = "(an object (type mug))"


def worker(memory_dir: str, method: str, repeat: int) -> None:
    """Child process: load the memory, then time ``repeat`` completions."""
    from queries import RobotMemory, parse_designator, to_cram

    memory = RobotMemory(memory_dir, method=method, cached_answers=0)  # every completion inferred
    designator = parse_designator(DESIGNATOR)
    memory.prepare()  # before timing: what every question needs
    times, result = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        result = next(memory.complete(designator, TASK, GOAL, PARAMETER))
        times.append(time.perf_counter() - start)
    print(json.dumps({"seconds": min(times), "first": times[0], "candidate": to_cram(result.designator)}))


def measure(memory_dir: Path, method: str, repeat: int, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--worker", method, "--memory", str(memory_dir), "--repeat", str(repeat)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"seconds": None, "note": f"timeout > {timeout:.0f} s"}
    if done.returncode != 0:
        return {"seconds": None, "note": done.stderr.strip().splitlines()[-1]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def simulated_memory(out: Path) -> Path:
    from sim_eval import protocol

    memory = out / "memory"
    if not (memory / "memory.json").is_file():
        print(f"learning a memory from the simulation's training phase into {out} ...", flush=True)
        protocol.run(out, protocol.Config(), phases=("training",))
    return memory


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--memory", type=Path, help="a learned memory (default: simulate one)")
    parser.add_argument("--repeat", type=int, default=3, help="completions per method (best counts)")
    parser.add_argument("--timeout", type=float, default=600, help="seconds per method")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(str(args.memory), args.worker, args.repeat)
        return 0
    memory_dir = args.memory or simulated_memory(ROOT / "out" / "bench-completion")
    from memory_builder import Memory

    formulas = Memory.open(memory_dir).formula_count
    print(f"memory {memory_dir}: {formulas} formulas; completing {DESIGNATOR} for {TASK} ({GOAL}) {PARAMETER}")
    fast = measure(memory_dir, "FastExact", args.repeat, args.timeout)
    enum = measure(memory_dir, "EnumerationAsk", args.repeat, args.timeout)
    print(
        f"  best of {args.repeat} completions in one process (the first one in brackets: "
        f"FastExact's per-formula caches are cold)"
    )
    for name, r in (("FastExact", fast), ("EnumerationAsk", enum)):
        shown = f"{r['seconds']:.3f} s ({r['first']:.3f} s)" if r["seconds"] is not None else r["note"]
        print(f"  {name:<15} {shown:>22}   {r.get('candidate', '')}")
    if fast["seconds"] is not None:
        verdict = "met" if fast["seconds"] <= 0.3 else "MISSED"
        print(f"  target FastExact <= 0.3 s: {verdict}")
        if enum["seconds"] is not None:
            ratio = enum["seconds"] / fast["seconds"]
            print(f"  EnumerationAsk / FastExact = {ratio:.1f}x (target >= 20x: {'met' if ratio >= 20 else 'MISSED'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
