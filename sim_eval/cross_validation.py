"""Measure how well the memory's success estimates carry over to kitchens it has not seen.

The measurement uses the training kitchens alone (thesis 7.1.2's
"correctly guessed success" without the test objects); run on demand:

    .venv/bin/python -m sim_eval.cross_validation OUT [--variances 0.1,0.3,1,3,10] [--folds 5]

``OUT`` is a ``robot-memory sim run --out OUT`` folder (either weight mode).
For every seed, its training kitchens are cut into ``--folds`` folds of whole
kitchens.  Each fold's kitchens are held out in turn: the memory learns the
other kitchens' episodes (``OUT/seed-*/training/*``), with closed-form weights
and then calibrated with each prior variance, and estimates the success of
every displacement of the held-out kitchens from its training designator
(listing 4.30), as the theoretical test does for the test objects.  Beside
it, the success share of the object's location in the other kitchens
(:func:`sim_eval.baselines.location_frequency`).  Printed: accuracy at 0.5 and
Brier score over all seeds' held-out displacements.

Folds are whole kitchens because a kitchen's displacements are not
independent, and the test objects stand in kitchens the memory has never
seen.  The test objects are never read.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

from memory_builder import learn
from queries import RobotMemory
from queries.notation import parse_designator
from sim_eval import baselines
from sim_eval.csv_files import read_csv
from sim_eval.statistics import examples
from sim_eval.strategies import DISPLACE, OBJECT_PARAMETER

Row = dict[str, str]


def estimates(memory_dir: Path, rows: Sequence[Row]) -> list[float]:
    """Return the memory's success estimate of each row's training designator."""
    memory = RobotMemory(memory_dir)
    return [
        memory.success_probability(*DISPLACE, {OBJECT_PARAMETER: parse_designator(r["designator"])}).success
        for r in rows
    ]


def seed_fold_estimates(
    seed_dir: Path, variances: Sequence[float], folds: int
) -> tuple[dict[str, list[float]], list[bool]]:
    """Every predictor's estimates of the seed's held-out displacements, and their outcomes."""
    rows = read_csv(seed_dir / "training.csv")
    kitchens = sorted({r["kitchen"] for r in rows})
    if len(kitchens) < 2 or folds < 2:
        raise ValueError(f"{seed_dir}: {len(kitchens)} training kitchen(s) cannot be cut into {folds} folds")
    found: dict[str, list[float]] = {}
    actual: list[bool] = []
    for fold in range(folds):
        held = set(kitchens[fold::folds])
        if not held:
            continue
        test = [r for r in rows if r["kitchen"] in held]
        kept = [r for r in rows if r["kitchen"] not in held]
        actual += [bool(int(r["success"])) for r in test]
        location = baselines.location_frequency(examples(kept))
        found.setdefault("frequency per location", []).extend(location([(r["type"], r["location"]) for r in test]))
        with tempfile.TemporaryDirectory() as tmp:
            memory_dir = Path(tmp) / "memory"
            learn([seed_dir / "training" / k for k in kitchens if k not in held], memory_dir)
            found.setdefault("memory, closed form", []).extend(estimates(memory_dir, test))
            for variance in variances:
                learn([], memory_dir, weights="calibrated", prior_variance=variance)
                found.setdefault(f"memory, calibrated, prior variance {variance:g}", []).extend(
                    estimates(memory_dir, test)
                )
    return found, actual


def main(argv: list[str] | None = None) -> int:
    """Run the cross-validation from the command line and print its table; return the exit status."""
    parser = argparse.ArgumentParser(prog="python -m sim_eval.cross_validation", description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="a robot-memory sim run --out folder")
    parser.add_argument("--variances", default="0.1,0.3,1,3,10", help="prior variances, comma-separated")
    parser.add_argument("--folds", type=int, default=5, help="folds of whole training kitchens per seed")
    args = parser.parse_args(argv)
    variances = [float(v) for v in args.variances.split(",")]
    seeds = sorted(args.out.glob("seed-*"))
    if not seeds:
        parser.error(f"{args.out}: no seed-* folders (not a robot-memory sim run --out folder)")
    pooled: dict[str, list[float]] = {}
    actual: list[bool] = []
    for seed_dir in seeds:
        try:
            found, outcomes = seed_fold_estimates(seed_dir, variances, args.folds)
        except ValueError as exc:
            parser.error(str(exc))
        for name, values in found.items():
            pooled.setdefault(name, []).extend(values)
        actual += outcomes
        print(f"{seed_dir.name}: {len(outcomes)} held-out displacements", file=sys.stderr)
    print(f"{len(actual)} displacements of {len(seeds)} seeds, {args.folds} folds of whole kitchens each")
    print(f"{'predictor':<48} {'accuracy at 0.5':>16} {'Brier score':>12}")
    for name, values in pooled.items():
        print(f"{name:<48} {100 * baselines.accuracy(values, actual):>15.1f}% {baselines.brier(values, actual):>12.4f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
