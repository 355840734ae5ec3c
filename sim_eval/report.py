"""The evaluation's report: table 7.3, success prediction, the reliability diagram, and table 7.4.

Table 7.3 is given over the seeds (CSV, PNG, text).
``robot-memory sim report OUT`` recomputes everything from the CSVs of
``OUT/seed-*/`` alone (thesis sections 7.1.2, 7.1.3): each table 7.3 line as
the mean over the seeds with its 95 % interval and the number of objects
behind it, beside the thesis's value; then how well the memory's success
estimates guess the informed test's outcomes, beside baselines trained on the
same training kitchens and the best any predictor from the designator's
properties can do (:mod:`sim_eval.baselines`); ``OUT/reliability.png`` shows
estimated against observed success.  Table 7.4 is measured on the first seed.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sim_eval import baselines
from sim_eval.csv_files import read_csv, write_csv
from sim_eval.experiment import seed_folders
from sim_eval.statistics import (
    PAIRED,
    Summary,
    ceilings,
    estimates,
    examples,
    is_share,
    outcomes,
    paired_differences,
    prediction,
    summarise,
    table_7_3,
    verdict,
)
from sim_eval.timing import TABLE

STATISTICS_CSV = "statistics.csv"
STATISTICS_PNG = "statistics.png"
RELIABILITY_PNG = "reliability.png"
TEST_PHASES = ("informed", "naive", "mln", "theory", "estimate")
RELIABILITY_BINS = 10


def phase_rows(folder: Path) -> dict[str, list[dict[str, str]]]:
    """Return the rows of every phase of a seed's folder, and ``estimated``: the theory and estimate phases'.

    A run from before the estimate phase has no ``estimate.csv``: no rows.
    """
    rows = {}
    for phase in ("training",) + TEST_PHASES:
        path = folder / f"{phase}.csv"
        rows[phase] = read_csv(path) if phase != "estimate" or path.exists() else []
    return {**rows, "estimated": rows["theory"] + rows["estimate"]}


def summaries_of(folders: Sequence[Path]) -> tuple[list[Summary], list[tuple[float, bool]]]:
    """Return the summary lines over the seed folders and every test object's (estimate, outcome), pooled.

    The lines are table 7.3 and the prediction lines, and the paired
    differences between the memory and each baseline on the test objects of
    all seeds.
    """
    runs, pairs, objects = [], [], []
    pooled: dict[str, list[float]] = {}
    strata: list[int] = []
    for seed, folder in enumerate(folders):
        rows = phase_rows(folder)
        runs.append(
            table_7_3(rows["informed"], rows["naive"], rows["mln"], rows["theory"], rows["estimated"])
            + prediction(rows["training"], rows["informed"], rows["estimated"])
        )
        found = outcomes(rows["informed"], rows["estimated"])
        pairs += found
        objects += examples(rows["informed"])
        for name, values in estimates(rows["training"], rows["informed"], rows["estimated"]).items():
            pooled.setdefault(name, []).extend(values)
        strata += [seed] * len(found)
    paired = paired_differences(pooled, [a for _, a in pairs], strata) if pooled else []
    return summarise(runs) + ceilings(objects, len(folders)) + paired, pairs


def weights_line(out: Path) -> str:
    """Which weights the run's memories have (its ``config.json``)."""
    config = out / "config.json"
    if not config.exists():
        config = seed_folders(out)[0] / "config.json"
    weights = json.loads(config.read_text()).get("weights", "closed-form")
    where = {
        "closed-form": "the thesis's c + ln(count), section 4.3",
        "calibrated": "docs/calibrated-weights.md",
        "backoff": "docs/success-estimates.md",
    }.get(weights, "")
    return f"Memory weights: {weights} ({where}); completions and expected objects rank as under the closed form"


def _number(value: float | None) -> str:
    if value is None:
        return "None"
    return f"{value:.3f}" if 0 < abs(value) < 1 else f"{value:.2f}".rstrip("0").rstrip(".")


def _cell(value: float | None) -> Any:
    return "" if value is None else round(value, 4)


def write_statistics(out: Path, summaries: Sequence[Summary]) -> None:
    """``OUT/statistics.csv`` (section, metric, mean, interval, seeds, objects, thesis) and its chart."""
    write_csv(
        out / STATISTICS_CSV,
        [
            {
                "section": s.section,
                "metric": s.metric,
                "mean": _cell(s.mean),
                "ci_low": _cell(s.low),
                "ci_high": _cell(s.high),
                "seeds": s.seeds,
                "objects": s.objects,
                "thesis": _cell(s.thesis),
            }
            for s in summaries
        ],
    )
    chart(summaries, out / STATISTICS_PNG)


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _error_bar(s: Summary) -> tuple[float, float]:
    """Return the distances from the mean down and up to the interval's ends (none without an interval).

    A bootstrap percentile interval need not hold the mean of
    the sample itself; an end on the wrong side is drawn at the mean.
    """
    if s.mean is None or s.low is None or s.high is None:
        return (0.0, 0.0)
    return (max(s.mean - s.low, 0.0), max(s.high - s.mean, 0.0))


def chart(summaries: Sequence[Summary], path: Path) -> None:
    """Draw bars of our means with their 95 % intervals beside the thesis's into ``path``.

    Percentages are on the left; tries, ranks, Brier scores and calibration
    errors on the right.
    """
    plt = _pyplot()
    groups = [
        [s for s in summaries if is_share(s.metric)],
        [s for s in summaries if not is_share(s.metric)],
    ]
    fig, axes = plt.subplots(1, 2, figsize=(17, 7), gridspec_kw={"width_ratios": [len(g) for g in groups]})
    for ax, group, unit in zip(axes, groups, ("%", "tries / rank / Brier score / calibration error")):
        xs = np.arange(len(group))
        means = [s.mean if s.mean is not None else 0 for s in group]
        errors = np.array([_error_bar(s) for s in group]).T
        ax.bar(xs - 0.2, means, 0.4, yerr=errors, capsize=3, label="ours (mean, 95 % interval)")
        ax.bar(xs + 0.2, [s.thesis if s.thesis is not None else 0 for s in group], 0.4, label="thesis")
        labels = [f"{s.section}\n{s.metric.replace(' (%)', '')}" for s in group]
        ax.set_xticks(list(xs), labels, rotation=65, ha="right", fontsize=6)
        ax.set_ylabel(unit)
        ax.legend(fontsize=8)
    fig.suptitle("Thesis table 7.3: simulated evaluation (mean over seeds) vs. thesis")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def reliability_chart(pairs: Sequence[tuple[float, bool]], path: Path) -> None:
    """Draw the reliability diagram of the memory's success estimates, with the objects per bin, into ``path``."""
    plt = _pyplot()
    table = baselines.reliability([e for e, _ in pairs], [a for _, a in pairs], RELIABILITY_BINS)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    top.plot([0, 1], [0, 1], linestyle="--", color="grey", label="perfectly calibrated")
    top.plot([r["estimated"] for r in table], [r["observed"] for r in table], marker="o", label="memory")
    for r in table:
        top.annotate(
            str(r["objects"]), (r["estimated"], r["observed"]), fontsize=7, xytext=(4, -10), textcoords="offset points"
        )
    top.set_ylabel("observed success (informed test)")
    top.set_xlim(0, 1)
    top.set_ylim(0, 1)
    top.legend(loc="upper left")
    top.set_title(f"Reliability of the estimated success ({len(pairs)} test objects)")
    bottom.bar(
        [(r["low"] + r["high"]) / 2 for r in table], [r["objects"] for r in table], width=1 / RELIABILITY_BINS * 0.9
    )
    bottom.set_xlabel("estimated success (theoretical test)")
    bottom.set_ylabel("objects")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _interval(s: Summary) -> str:
    if s.low is None or s.high is None:
        return ""
    return f"[{_number(s.low)}, {_number(s.high)}]"


def format_statistics(summaries: Sequence[Summary], seeds: int) -> str:
    """Table 7.3 and the prediction lines: mean, 95 % interval, objects, thesis."""
    lines = [f"{f'Table 7.3 over {seeds} seed(s)':<72}{'mean':>8}{'95 % interval':>18}{'objects':>9}{'thesis':>8}"]
    section = None
    for s in summaries:
        if s.section != section:
            section = s.section
            lines.append(section)
        lines.append(f"  {s.metric:<70}{_number(s.mean):>8}{_interval(s):>18}{s.objects:>9}{_number(s.thesis):>8}")
    return "\n".join(lines)


def format_table_7_4(rows: Sequence[Mapping[str, Any]]) -> str:
    """Table 7.4: seconds per memory and method, with the formula counts, beside the thesis's."""
    if not rows:
        return "Table 7.4: not measured (no test object)"
    weights = rows[0].get("weights") or "closed-form"
    lines = [
        f"Table 7.4: one designator completion of {rows[0]['designator']} ({weights} weights)",
        f"{'memory':<22}{'formulas (thesis)':>18}  {'method':<16}{'seconds (thesis)':>22}{'cold, with loading':>20}",
    ]
    for r in rows:
        memory = "with GOAL-PERFORM" if int(r["goal_perform"]) else "without GOAL-PERFORM"
        ok = r["status"] == "ok"
        seconds = f"{float(r['seconds']):.2f}" if ok else r["status"]
        cold = f"{float(r['first_seconds']):.2f}" if ok else ""
        lines.append(
            f"{memory:<22}{str(r['formulas']) + ' (' + str(r['thesis_formulas']) + ')':>18}  "
            f"{r['method']:<16}{seconds + ' (' + str(r['thesis_seconds']) + ')':>22}{cold:>20}"
        )
    return "\n".join(lines)


def report(out: Path) -> str:
    """Recompute the statistics of the run in ``out`` from its CSVs; add table 7.4 if measured.

    This writes statistics.csv/png and reliability.png and returns the
    report's text.
    """
    folders = seed_folders(out)
    if not folders:
        raise FileNotFoundError(2, "no run found", str(out / "seed-0" / "informed.csv"))
    summaries, pairs = summaries_of(folders)
    write_statistics(out, summaries)
    reliability_chart(pairs, out / RELIABILITY_PNG)
    text = f"{weights_line(out)}\n\n" + format_statistics(summaries, len(folders))
    if any(s.section == PAIRED for s in summaries):
        text += "\n" + verdict([s for s in summaries if s.section == PAIRED])
    timing = folders[0] / TABLE
    if timing.exists():
        text += "\n\n" + format_table_7_4(read_csv(timing))
    return text
