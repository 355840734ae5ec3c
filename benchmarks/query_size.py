"""Cost of a success query against the number of properties it names.

    .venv/bin/python benchmarks/query_size.py [--sizes 25,50,100,200,400,1000] [--timeout 120]

A small memory is learned (mugs picked up and dropped); the query names the
mug's two learned properties and n more that the memory never saw, as a
hostile or careless caller might.  Each size runs in its own process twice:
as the project answers it (pracmln speed-ups installed, unusable property
objects left out of the evidence, :mod:`queries.reduction`) and as the
baseline (pracmln's own evidence handling, the full evidence).  The answers
must agree; the target is 2 s or less at 400 properties.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"


def worker(memory_dir: str, mode: str, size: int) -> None:
    """Child process: one query, timed after the memory is loaded."""
    sys.path.insert(0, str(ROOT))
    from pracmln_fastexact import speedups

    from memory_builder.designator import Designator
    from queries import RobotMemory

    if mode == "baseline":
        speedups.uninstall()
    memory = RobotMemory(memory_dir, reduce=mode != "baseline")
    memory._mln(False)
    designator = Designator(
        "object", (("TYPE", "MUG"), ("COLOR", "RED")) + tuple((f"K{i}", f"v{i}") for i in range(size))
    )
    start = time.perf_counter()
    estimate = memory.success_probability(TASK, GOAL, {"?OBJ": designator})
    print(json.dumps({"seconds": time.perf_counter() - start, "success": estimate.success}))


def measure(memory_dir: Path, mode: str, size: int, timeout: float) -> dict:
    cmd = [sys.executable, __file__, "--worker", mode, "--memory", str(memory_dir), "--size", str(size)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    except subprocess.TimeoutExpired:
        return {"seconds": None}
    if done.returncode:
        raise SystemExit(done.stderr)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="25,50,100,200,400,1000")
    parser.add_argument("--timeout", type=float, default=120.0)
    parser.add_argument("--worker", choices=["project", "baseline"])
    parser.add_argument("--memory")
    parser.add_argument("--size", type=int)
    args = parser.parse_args()
    if args.worker:
        worker(args.memory, args.worker, args.size)
        return
    sys.path.insert(0, str(ROOT))
    from memory_builder import learn
    from memory_builder.designator import Designator
    from memory_builder.log_writer import Goal, write_goals

    mug = {"?OBJ": Designator("object", (("TYPE", "MUG"), ("COLOR", "RED")))}
    with tempfile.TemporaryDirectory() as tmp:
        episode = write_goals(
            Path(tmp) / "episode",
            [Goal([["OBJECT-IN-HAND", "?OBJ"]], mug), Goal([["OBJECT-IN-HAND", "?OBJ"]], mug, "DROPPED")],
        )
        learn([episode], Path(tmp) / "memory")
        print(f"{'properties':>10} {'project':>10} {'baseline':>10} {'ratio':>8}")
        baseline_done = True
        for size in (int(s) for s in args.sizes.split(",")):
            project = measure(Path(tmp) / "memory", "project", size, args.timeout)
            baseline = (
                measure(Path(tmp) / "memory", "baseline", size, args.timeout) if baseline_done else {"seconds": None}
            )
            baseline_done = baseline["seconds"] is not None  # larger sizes would time out too
            if baseline_done:
                assert abs(project["success"] - baseline["success"]) < 1e-9, (project, baseline)
            b = f"{baseline['seconds']:.3f} s" if baseline["seconds"] is not None else f"> {args.timeout:g} s"
            ratio = f"{baseline['seconds'] / project['seconds']:.0f}x" if baseline["seconds"] else "-"
            print(f"{size + 2:>10} {project['seconds']:>8.3f} s {b:>10} {ratio:>8}")
            if size == 400:
                print(f"{'':>10} target <= 2 s at 400 properties: {'met' if project['seconds'] <= 2 else 'MISSED'}")


if __name__ == "__main__":
    main()
