"""Table 7.4: the time of one designator completion (thesis section 7.1.3).

The first completion of the first test object's test designator for the
``?OBJ`` of ``achieve (loc ?obj ?loc)`` is timed with FastExact (chapter 5)
and with pracmln's EnumerationAsk, on the learned memory (``OUT/memory``)
and on one learned from the same training logs with the GOAL-PERFORM nodes
kept (``OUT/memory-perform``).  (The thesis timed ``(an object (type mug))``
for ``achieve (object-in-hand ?obj)``; the method is the same.)  Each
measurement runs in its own process, ended after a timeout.  The first
completion on a freshly opened memory includes loading the MLN
(``first_seconds``); ``seconds`` is a second, identical completion.

    python -m sim_eval.timing MEMORY_DIR METHOD DESIGNATOR   # one measurement, prints JSON
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sim_eval.csv_files import read_csv, write_csv
from sim_eval.protocol import MEMORY
from sim_eval.sampling import load_kitchens
from sim_eval.strategies import DISPLACE, OBJECT_PARAMETER

TABLE = "table74.csv"
PERFORM_MEMORY = "memory-perform"
METHODS = ("FastExact", "EnumerationAsk")
#: Table 7.4 and section 7.1.3: formulas and seconds without / with GOAL-PERFORM.
THESIS_FORMULAS = {False: 547, True: 5169}
THESIS_SECONDS = {
    (False, "FastExact"): 3,
    (False, "EnumerationAsk"): 8,
    (True, "FastExact"): 128,
    (True, "EnumerationAsk"): 256,
}


def learn_perform_memory(out: Path) -> Path:
    """Learn ``OUT/memory-perform`` from the training logs with ``keep_goal_perform=True``; return its path.

    It has the weights of ``OUT/memory``.  Episodes learned already are
    recognised, so this can be redone.
    """
    from memory_builder import Memory, learn

    weights = Memory.open(out / MEMORY).weight_mode
    training = sorted(p for p in (out / "training").iterdir() if p.is_dir())
    learn(training, out / PERFORM_MEMORY, keep_goal_perform=True, weights=weights)
    return out / PERFORM_MEMORY


def measure(memory_dir: Path, method: str, designator: str, timeout: float) -> dict[str, Any]:
    """Time one completion in a subprocess; ``status`` says ``timeout >N s`` if it took too long."""
    command = [sys.executable, "-m", "sim_eval.timing", str(memory_dir), method, designator]
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return {"status": f"timeout >{timeout:g} s", "seconds": "", "first_seconds": "", "completion": ""}
    except subprocess.CalledProcessError as exc:
        raise RuntimeError(f"{' '.join(command)} failed:\n{exc.stderr}") from exc
    return {"status": "ok", **json.loads(done.stdout.strip().splitlines()[-1])}


def table_7_4(out: Path, timeout: float, progress: bool = False) -> list[dict[str, Any]]:
    """Measure (or, if ``OUT/table74.csv`` exists, read) table 7.4; no rows without a test object."""
    if (out / TABLE).exists():
        return read_csv(out / TABLE)
    tests = [k for k in load_kitchens(out / "kitchens.json") if k.test and k.objects]
    if not tests:
        return []
    from memory_builder import Memory
    from queries import to_cram

    designator = to_cram(tests[0].objects[0].test_designator())
    memories = {False: out / MEMORY, True: learn_perform_memory(out)}
    runs = [(perform, method) for perform in memories for method in METHODS]
    rows = []
    for perform, method in tqdm(runs, desc="table 7.4", unit="completion", disable=not progress):
        directory = memories[perform]
        rows.append(
            {
                "goal_perform": int(perform),
                "formulas": Memory.open(directory).formula_count,
                "weights": Memory.open(directory).weight_mode,
                "method": method,
                **measure(directory, method, designator, timeout),
                "thesis_formulas": THESIS_FORMULAS[perform],
                "thesis_seconds": THESIS_SECONDS[(perform, method)],
                "designator": designator,
            }
        )
    write_csv(out / TABLE, rows)
    return rows


def main(argv: Sequence[str]) -> int:
    """One measurement (run by :func:`measure`): print its seconds as JSON."""
    from queries import RobotMemory, parse_designator, to_cram

    memory_dir, method, text = argv
    memory = RobotMemory(memory_dir, method=method, cached_answers=0)  # the second completion is inferred too
    designator = parse_designator(text)
    start = time.perf_counter()
    completion = next(memory.complete(designator, *DISPLACE, OBJECT_PARAMETER))
    first = time.perf_counter()
    next(memory.complete(designator, *DISPLACE, OBJECT_PARAMETER))
    second = time.perf_counter()
    print(
        json.dumps(
            {
                "first_seconds": round(first - start, 3),
                "seconds": round(second - first, 3),
                "completion": to_cram(completion.designator),
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
