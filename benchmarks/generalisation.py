"""Learning curves under known laws: the memory's success estimates against the truth.

    .venv/bin/python benchmarks/generalisation.py [--goals 30,100,300,1000,3000] [--tests 1000]
                                                  [--replicates 1] [--workers 2] [--out out/generalisation]

For each law of :mod:`sim_eval.known_laws` and each number of training goals,
the training goals are written in the CRAM log format, learned with every
weight mode and asked about ``--tests`` fresh designators; the baselines
are trained on the same goals.  Printed per law and size: each predictor's
mean squared error to the true probability (expected Brier score minus the
Bayes limit), the best of the others and the default estimator's distance
to it, with the targets of the success-estimates work: within 0.005 of the
best for 300 goals and more, and at most 0.01 at 3,000.  Written to
``--out``: ``generalisation.csv`` and ``generalisation.png`` (the curves).
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from memory_builder.memory import WEIGHT_MODES  # noqa: E402
from sim_eval.known_laws import LAWS, Point, evaluate  # noqa: E402

DEFAULT = "memory, backoff"
#: (at least this many goals, the largest distance to the best predictor allowed), and the error at 3,000
TARGET_GAP, TARGET_AT_3000 = (300, 0.005), 0.01


def _run(job: tuple[str, int, int, int]) -> list[Point]:
    from threadpoolctl import threadpool_limits

    law, goals, tests, replicates = job
    with threadpool_limits(1):  # one core per worker: BLAS threads of two workers would fight over two cores
        return evaluate(law, goals, tests, replicates, WEIGHT_MODES)


def _table(points: list[Point], law: str) -> str:
    sizes = sorted({p.goals for p in points if p.law == law})
    found = {(p.predictor, p.goals): p.mse for p in points if p.law == law}
    predictors = sorted({p.predictor for p in points if p.law == law}, key=lambda n: (not n.startswith("memory"), n))
    lines = [
        f"law {law!r}: mean squared error to the true probability",
        f"{'predictor':<38}" + "".join(f"{n:>9}" for n in sizes),
    ]
    for name in predictors:
        lines.append(f"{name:<38}" + "".join(f"{found.get((name, n), float('nan')):>9.4f}" for n in sizes))
    verdicts = []
    for n in sizes:
        others = [(v, name) for (name, m), v in found.items() if m == n and name != DEFAULT]
        best, best_name = min(others)
        gap = found[(DEFAULT, n)] - best
        ok = (n < TARGET_GAP[0] or gap <= TARGET_GAP[1]) and (n != 3000 or found[(DEFAULT, n)] <= TARGET_AT_3000)
        target = [f"<= {TARGET_GAP[1]}" if n >= TARGET_GAP[0] else "none"] + (
            [f"MSE <= {TARGET_AT_3000}"] if n == 3000 else []
        )
        verdicts.append(
            f"  N={n:>5}: best other {best:.4f} ({best_name}); {DEFAULT} - best = {gap:+.4f} "
            f"(target {', '.join(target)}) {'PASS' if ok else 'MISS'}"
        )
    return "\n".join(lines + verdicts)


def _chart(points: list[Point], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = sorted(LAWS)
    fig, axes = plt.subplots(2, 3, figsize=(16, 9), sharex=True)
    for ax, law in zip(axes.ravel(), laws):
        mine = [p for p in points if p.law == law]
        names = {p.predictor for p in mine}
        groups = {  # the memory's modes, and the best table of each kind per size
            **{n: [p for p in mine if p.predictor == n] for n in sorted(names) if n.startswith("memory")},
            **{
                n: [p for p in mine if p.predictor == n]
                for n in ("decision tree", "logistic regression", "gradient boosting")
            },
        }
        for kind, test in (
            (
                "best single-property table",
                lambda n: n.startswith("Laplace") and " x " not in n and n != "Laplace overall",
            ),
            ("best pair table", lambda n: " x " in n),
        ):
            best = {}
            for p in mine:
                if test(p.predictor) and (p.goals not in best or p.mse < best[p.goals].mse):
                    best[p.goals] = p
            groups[kind] = list(best.values())
        groups["Laplace overall"] = [p for p in mine if p.predictor == "Laplace overall"]
        for name, series in groups.items():
            series = sorted(series, key=lambda p: p.goals)
            style = (
                {"linewidth": 2.5}
                if name == DEFAULT
                else ({"linewidth": 1.5} if name.startswith("memory") else {"linewidth": 1, "linestyle": "--"})
            )
            ax.plot(
                [p.goals for p in series],
                [max(p.mse, 1e-5) for p in series],
                marker="o",
                markersize=3,
                label=name,
                **style,
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"law: {law}")
        ax.set_xlabel("training goals")
        ax.set_ylabel("MSE to the true probability")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Success estimates under known laws (benchmarks/generalisation.py)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--goals", default="30,100,300,1000,3000", help="training goals per point (comma-separated)")
    parser.add_argument("--tests", type=int, default=1000, help="fresh test designators per point (default 1000)")
    parser.add_argument("--replicates", type=int, default=1, help="training sets per point, averaged (default 1)")
    parser.add_argument("--laws", default=",".join(sorted(LAWS)), help="laws (comma-separated)")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--out", default="out/generalisation", help="folder for the CSV and the PNG")
    args = parser.parse_args(argv)
    sizes = [int(n) for n in args.goals.split(",")]
    laws = args.laws.split(",")
    jobs = sorted(((law, n, args.tests, args.replicates) for law in laws for n in sizes), key=lambda j: -j[1])
    start = time.perf_counter()
    points: list[Point] = []
    with ProcessPoolExecutor(args.workers) as pool:
        for found in pool.map(_run, jobs):
            points += found
    seconds = time.perf_counter() - start
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "generalisation.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["law", "goals", "predictor", "mse", "replicate_sd"])
        for p in sorted(points, key=lambda p: (p.law, p.goals, p.predictor)):
            writer.writerow([p.law, p.goals, p.predictor, f"{p.mse:.6f}", f"{p.spread:.6f}"])
    _chart(points, out / "generalisation.png")
    for law in laws:
        print(_table(points, law) + "\n")
    print(
        f"{len(jobs)} points, {args.tests} test designators and {args.replicates} replicate(s) each, "
        f"{args.workers} workers: {seconds:.0f} s; {out / 'generalisation.csv'}, {out / 'generalisation.png'}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
