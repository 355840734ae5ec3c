"""The evaluation's report: table 7.3 from the CSVs (CSV, PNG chart, text) and table 7.4.

``robot-memory sim report OUT`` recomputes it from ``OUT/<phase>.csv`` and
``OUT/table74.csv`` alone (thesis sections 7.1.2, 7.1.3).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from sim_eval.csv_files import read_csv, write_csv
from sim_eval.statistics import Statistic, table_7_3
from sim_eval.timing import TABLE

STATISTICS_CSV = "statistics.csv"
STATISTICS_PNG = "statistics.png"
TEST_PHASES = ("informed", "naive", "mln", "theory")


def statistics_of(out: Path) -> list[Statistic]:
    """Table 7.3 from the four test CSVs of a run."""
    rows = {phase: read_csv(out / f"{phase}.csv") for phase in TEST_PHASES}
    return table_7_3(rows["informed"], rows["naive"], rows["mln"], rows["theory"])


def _number(value: float | None) -> str:
    return "None" if value is None else f"{value:.2f}".rstrip("0").rstrip(".")


def write_statistics(out: Path, statistics: Sequence[Statistic]) -> None:
    """``OUT/statistics.csv`` (section, metric, ours, thesis) and ``OUT/statistics.png``."""
    write_csv(
        out / STATISTICS_CSV,
        [
            {
                "section": s.section,
                "metric": s.metric,
                "ours": "" if s.ours is None else round(s.ours, 4),
                "thesis": "" if s.thesis is None else s.thesis,
            }
            for s in statistics
        ],
    )
    chart(statistics, out / STATISTICS_PNG)


def chart(statistics: Sequence[Statistic], path: Path) -> None:
    """Bars of ours beside the thesis's: percentages left, tries and ranks right."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [
        [s for s in statistics if s.metric.endswith("(%)")],
        [s for s in statistics if not s.metric.endswith("(%)")],
    ]
    fig, axes = plt.subplots(1, 2, figsize=(15, 6.5), gridspec_kw={"width_ratios": [len(g) for g in groups]})
    for ax, group, unit in zip(axes, groups, ("%", "tries / rank")):
        xs = range(len(group))
        for offset, label, values in (
            (-0.2, "ours", [s.ours for s in group]),
            (0.2, "thesis", [s.thesis for s in group]),
        ):
            ax.bar([x + offset for x in xs], [v if v is not None else 0 for v in values], 0.4, label=label)
        ax.set_xticks(
            list(xs),
            [f"{s.section}\n{s.metric.replace(' (%)', '')}" for s in group],
            rotation=60,
            ha="right",
            fontsize=7,
        )
        ax.set_ylabel(unit)
        ax.legend()
    fig.suptitle("Thesis table 7.3: simulated evaluation vs. thesis")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def format_statistics(statistics: Sequence[Statistic]) -> str:
    """Table 7.3, ours beside the thesis's, section by section."""
    lines, section = [f"{'Table 7.3':<56}{'ours':>8}{'thesis':>8}"], None
    for s in statistics:
        if s.section != section:
            section = s.section
            lines.append(section)
        lines.append(f"  {s.metric:<54}{_number(s.ours):>8}{_number(s.thesis):>8}")
    return "\n".join(lines)


def format_table_7_4(rows: Sequence[Mapping[str, Any]]) -> str:
    """Table 7.4: seconds per memory and method, with the formula counts, beside the thesis's."""
    if not rows:
        return "Table 7.4: not measured (no test object)"
    lines = [
        f"Table 7.4: one designator completion of {rows[0]['designator']}",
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
    """Recompute table 7.3 from the CSVs (writing its CSV and PNG); add table 7.4 if measured."""
    statistics = statistics_of(out)
    write_statistics(out, statistics)
    text = format_statistics(statistics)
    if (out / TABLE).exists():
        text += "\n\n" + format_table_7_4(read_csv(out / TABLE))
    return text
