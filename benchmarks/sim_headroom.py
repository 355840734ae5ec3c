"""How much a designator could tell beyond its location, on a finished simulation; run on demand:

    .venv/bin/python benchmarks/sim_headroom.py OUT

``OUT`` is the folder of ``robot-memory sim run --out OUT``. The simulation's
target asks the memory's Brier score to beat the frequency per location. This
prints two things that say how much room there is:

* per location, the memory's summed Brier score minus the location
  frequency's on the same test objects (negative: the memory is better there);
* a diagnostic ceiling: each (type, location) cell's training share shrunk
  towards its location's, ``(s + k p_loc) / (n + k)``, for several ``k``,
  each scored on the test objects.  ``k`` is picked here *by looking at the
  test objects*, so the best line is an optimistic bound on what the
  designator's type adds to its location, never a predictor to use or report
  as one (docs/success-estimates.md, "Measured on the simulation").
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

SHRINKAGE = (1, 2, 4, 8, 16, 32, 64)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="a finished simulation's folder")
    args = parser.parse_args()

    from sim_eval.baselines import location_frequency
    from sim_eval.experiment import seed_folders
    from sim_eval.report import phase_rows
    from sim_eval.statistics import outcomes

    by_location: dict[str, list[float]] = defaultdict(list)
    reference: list[float] = []
    ceiling: dict[int, list[float]] = defaultdict(list)
    for folder in seed_folders(args.out):
        rows = phase_rows(folder)
        training, informed, estimated = rows["training"], rows["informed"], rows["estimated"]
        train = [(r["type"], r["location"], bool(int(r["success"]))) for r in training]
        cells = [(r["type"], r["location"]) for r in estimated]
        place = location_frequency(train)(cells)
        successes, counts = Counter(), Counter()
        for t, loc, s in train:
            successes[(t, loc)] += s
            counts[(t, loc)] += 1
        for (estimate, actual), p_loc, cell in zip(outcomes(informed, estimated), place, cells):
            by_location[cell[1]].append((estimate - actual) ** 2 - (p_loc - actual) ** 2)
            reference.append((p_loc - actual) ** 2)
            for k in SHRINKAGE:
                shrunk = (successes[cell] + k * p_loc) / (counts[cell] + k)
                ceiling[k].append((shrunk - actual) ** 2)
    if not reference:
        print(f"{args.out}: no finished seed (seed-N/theory.csv)", file=sys.stderr)
        return 1
    n = len(reference)
    print(f"{n} test objects; Brier score of the frequency per location: {np.mean(reference):.4f}")
    print("memory - frequency per location, Brier score summed over each location's objects (and / all objects):")
    for location, diffs in sorted(by_location.items()):
        print(f"  {location:40s} {len(diffs):5d} objects  {sum(diffs):+7.2f}  ({sum(diffs) / n:+.4f})")
    total = sum(sum(d) for d in by_location.values()) / n
    print(f"  {'all':40s} {n:5d} objects  {total:+.4f} per object")
    print("(type, location) share shrunk to the location's, chosen on the test objects (a bound, not a predictor):")
    for k in SHRINKAGE:
        brier = float(np.mean(ceiling[k]))
        print(f"  k = {k:3d}: Brier {brier:.4f}, minus the location frequency's {brier - np.mean(reference):+.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
