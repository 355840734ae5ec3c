"""The statistics of thesis table 7.3, computed from the tests' CSV rows (section 7.1.2).

* *Successful grasps* -- the share of objects displaced (informed, mln,
  naive) or, in theory, completed to the training location;
* *Average estimated success rate* -- the mean success estimate of the
  theoretical test;
* *Correctly guessed success* -- the share of objects whose estimate,
  binarised at 0.5 (0.5 and above: success), matches the informed test;
* *Successfully guessed objects for a location* -- the share of objects
  whose type is among the objects the memory expects at their location
  (probability above the memory's negligible level);
* *Average location rank* -- the mean rank of the true type among them;
* *Average tries* -- the mean number of tries of the successful and of the
  unsuccessful completions (``None`` if there are none).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from statistics import mean

Row = Mapping[str, str]
THRESHOLD = 0.5


@dataclass(frozen=True)
class Statistic:
    """One line of table 7.3: our value beside the thesis's."""

    section: str
    metric: str
    ours: float | None
    thesis: float | None


#: Table 7.3 of the thesis, section by section, in its order.
INFORMED = "Fully Informed Object Displacement"
MLN, NAIVE = "MLN Completion", "Naive Completion"
MLN_THEORY, NAIVE_THEORY = "MLN Completion (in Theory)", "Naive Completion (in Theory)"
SUCCESS = "Successful grasps (%)"
TRIES_OK, TRIES_FAILED = "Average tries for successful grasps", "Average tries for unsuccessful grasps"
THESIS_TABLE_7_3: dict[tuple[str, str], float | None] = {
    (INFORMED, SUCCESS): 62,
    (INFORMED, "Average estimated success rate (%)"): 64,
    (INFORMED, "Correctly guessed success assuming threshold 0.5 (%)"): 78,
    (INFORMED, "Successfully guessed objects for a location (%)"): 98,
    (INFORMED, "Average location rank"): 3.16,
    (MLN, SUCCESS): 54,
    (MLN, TRIES_OK): 1.41,
    (MLN, TRIES_FAILED): 1.83,
    (NAIVE, SUCCESS): 66,
    (NAIVE, TRIES_OK): 2.45,
    (NAIVE, TRIES_FAILED): 7.0,
    (MLN_THEORY, SUCCESS): 80,
    (MLN_THEORY, TRIES_OK): 1.63,
    (MLN_THEORY, TRIES_FAILED): 1.50,
    (NAIVE_THEORY, SUCCESS): 100,
    (NAIVE_THEORY, TRIES_OK): 4.58,
    (NAIVE_THEORY, TRIES_FAILED): None,
}


def _mean(values: Iterable[float]) -> float | None:
    values = list(values)
    return mean(values) if values else None


def _percent(flags: Iterable[bool]) -> float | None:
    share = _mean(float(f) for f in flags)
    return None if share is None else 100 * share


def completion(rows: Sequence[Row], success: str = "success", tries: str = "tries") -> list[float | None]:
    """Successful grasps (%) and the average tries of successes and failures."""
    ok = [bool(int(r[success])) for r in rows]
    return [
        _percent(ok),
        _mean(int(r[tries]) for r, s in zip(rows, ok) if s),
        _mean(int(r[tries]) for r, s in zip(rows, ok) if not s),
    ]


def informed_rows(informed: Sequence[Row], theory: Sequence[Row]) -> list[float | None]:
    """The first part of table 7.3: the informed test beside the theoretical estimates."""
    actual = {(r["kitchen"], r["object"]): bool(int(r["success"])) for r in informed}
    estimates = [float(r["estimated_success"]) for r in theory]
    guessed = [(e >= THRESHOLD) == actual[(r["kitchen"], r["object"])] for r, e in zip(theory, estimates)]
    ranks = [int(r["type_rank"]) for r in theory if r["type_rank"] != ""]
    average = _mean(estimates)
    return [
        _percent(actual.values()),
        None if average is None else 100 * average,
        _percent(guessed),
        _percent(r["type_rank"] != "" for r in theory),
        _mean(ranks),
    ]


def table_7_3(
    informed: Sequence[Row], naive: Sequence[Row], mln: Sequence[Row], theory: Sequence[Row]
) -> list[Statistic]:
    """Every line of table 7.3 from the rows of the four test CSVs."""
    ours = (
        informed_rows(informed, theory)
        + completion(mln)
        + completion(naive)
        + completion(theory, "mln_success", "mln_tries")
        + completion(theory, "naive_success", "naive_tries")
    )
    return [
        Statistic(section, metric, value, thesis)
        for ((section, metric), thesis), value in zip(THESIS_TABLE_7_3.items(), ours, strict=True)
    ]
