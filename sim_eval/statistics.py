"""The statistics of thesis table 7.3, computed from the tests' CSV rows (section 7.1.2).

* *Successful grasps* -- the share of objects displaced (informed, mln,
  naive) or, in theory, completed to the training location;
* *Average estimated success rate* -- the mean success estimate of the
  theoretical test and the estimate phase (every test kitchen's objects);
* *Correctly guessed success* -- the share of objects whose estimate,
  binarised at 0.5 (0.5 and above: success), matches the informed test;
* *Successfully guessed objects for a location* -- the share of objects
  whose type is among the objects the memory expects at their location
  (probability above the memory's negligible level);
* *Average location rank* -- the mean rank of the true type among them;
* *Average tries* -- the mean number of tries of the successful and of the
  unsuccessful completions (``None`` if there are none).

Every value comes with the number of objects behind it.  Runs with several
seeds are summarised by :func:`summarise`: the mean over the seeds and its
95 % confidence interval (Student's t over the per-seed values).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from statistics import mean

import numpy as np
from scipy import stats

from sim_eval import baselines

Row = Mapping[str, str]
THRESHOLD = 0.5


@dataclass(frozen=True)
class Statistic:
    """One line of table 7.3: our value beside the thesis's."""

    section: str
    metric: str
    ours: float | None
    thesis: float | None
    objects: int = 0  #: how many objects the value is computed from


@dataclass(frozen=True)
class Summary:
    """One line of table 7.3 over several seeds: mean and 95 % interval beside the thesis's."""

    section: str
    metric: str
    mean: float | None
    low: float | None  #: bounds of the 95 % confidence interval of the mean (None for one seed)
    high: float | None
    seeds: int  #: seeds with a value
    objects: int  #: objects behind the values of all seeds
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


Value = tuple[float | None, int]  #: a statistic and the number of objects behind it


def _mean(values: Iterable[float]) -> Value:
    values = list(values)
    return (mean(values) if values else None), len(values)


def _percent(flags: Iterable[bool]) -> Value:
    share, n = _mean(float(f) for f in flags)
    return (None if share is None else 100 * share), n


def completion(rows: Sequence[Row], success: str = "success", tries: str = "tries") -> list[Value]:
    """Successful grasps (%) and the average tries of successes and failures."""
    ok = [bool(int(r[success])) for r in rows]
    return [
        _percent(ok),
        _mean(int(r[tries]) for r, s in zip(rows, ok) if s),
        _mean(int(r[tries]) for r, s in zip(rows, ok) if not s),
    ]


def outcomes(informed: Sequence[Row], estimated: Sequence[Row]) -> list[tuple[float, bool]]:
    """(estimated success, actual success) of every test object with an estimate, in the order of ``estimated``."""
    actual = {(r["kitchen"], r["object"]): bool(int(r["success"])) for r in informed}
    return [(float(r["estimated_success"]), actual[(r["kitchen"], r["object"])]) for r in estimated]


def informed_rows(
    informed: Sequence[Row], theory: Sequence[Row], estimated: Sequence[Row] | None = None
) -> list[Value]:
    """Return the first part of table 7.3: the informed test beside the theoretical estimates.

    The estimates are those of ``estimated`` (the theory and estimate phases'
    rows, :mod:`sim_eval.protocol`), or of ``theory``; the ranks are the theoretical test's.
    """
    pairs = outcomes(informed, theory if estimated is None else estimated)
    ranks = [int(r["type_rank"]) for r in theory if r["type_rank"] != ""]
    average, n = _mean(e for e, _ in pairs)
    return [
        _percent(bool(int(r["success"])) for r in informed),
        (None if average is None else 100 * average, n),
        _percent((e >= THRESHOLD) == a for e, a in pairs),
        _percent(r["type_rank"] != "" for r in theory),
        _mean(ranks),
    ]


def table_7_3(
    informed: Sequence[Row],
    naive: Sequence[Row],
    mln: Sequence[Row],
    theory: Sequence[Row],
    estimated: Sequence[Row] | None = None,
) -> list[Statistic]:
    """Every line of table 7.3 from the rows of the test CSVs (the estimates as in :func:`informed_rows`)."""
    ours = (
        informed_rows(informed, theory, estimated)
        + completion(mln)
        + completion(naive)
        + completion(theory, "mln_success", "mln_tries")
        + completion(theory, "naive_success", "naive_tries")
    )
    return [
        Statistic(section, metric, value, thesis, n)
        for ((section, metric), thesis), (value, n) in zip(THESIS_TABLE_7_3.items(), ours, strict=True)
    ]


def is_share(metric: str) -> bool:
    """Whether a statistic is a percentage (its name says ``(%)``)."""
    return "(%)" in metric


def interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float | None, float | None]:
    """Return the ``confidence`` interval of the mean of ``values`` (Student's t); None for fewer than two.

    >>> interval([1.0, 2.0, 3.0])
    (-0.484..., 4.484...)
    """
    if len(values) < 2:
        return None, None
    sem = stats.sem(values)
    if sem == 0:
        return float(np.mean(values)), float(np.mean(values))
    low, high = stats.t.interval(confidence, len(values) - 1, loc=np.mean(values), scale=sem)
    return float(low), float(high)


def summarise(runs: Sequence[Sequence[Statistic]]) -> list[Summary]:
    """Each statistic over the runs of several seeds (the same lines in the same order)."""
    summaries = []
    for lines in zip(*runs, strict=True):
        values = [s.ours for s in lines if s.ours is not None]
        low, high = interval(values)
        first = lines[0]
        if low is not None and high is not None:  # a share's interval stays within 0..100 %, others above 0
            low, high = max(low, 0.0), (min(high, 100.0) if is_share(first.metric) else high)
        summaries.append(
            Summary(
                first.section,
                first.metric,
                float(np.mean(values)) if values else None,
                low,
                high,
                len(values),
                sum(s.objects for s in lines),
                first.thesis,
            )
        )
    return summaries


#: The lines beside table 7.3 on how well success can be guessed (not in the thesis).
PREDICTION = "Success prediction (beyond table 7.3)"
GUESSED = "Correctly guessed success at 0.5 (%)"
BRIER = "Brier score"
CALIBRATION = "Calibration error (10 bins)"
PREDICTORS = (
    "memory",
    "majority class",
    "frequency per (type, location)",
    "frequency per location",
    "decision tree",
)


def examples(rows: Sequence[Row]) -> list[tuple[str, str, bool]]:
    """(type, location, success) of each row of a phase CSV."""
    return [(r["type"], r["location"], bool(int(r["success"]))) for r in rows]


def estimates(training: Sequence[Row], informed: Sequence[Row], estimated: Sequence[Row]) -> dict[str, list[float]]:
    """Return every predictor's success probability of each test object of ``estimated``, in its order.

    The predictors are the memory and the baselines trained on the same
    training kitchens.
    """
    train = examples(training)
    cells = [(r["type"], r["location"]) for r in estimated]
    return {
        "memory": [e for e, _ in outcomes(informed, estimated)],
        "majority class": baselines.majority(train)(cells),
        "frequency per (type, location)": baselines.frequency(train)(cells),
        "frequency per location": baselines.location_frequency(train)(cells),
        "decision tree": baselines.decision_tree(train)(cells),
    }


#: how each prediction line scores the probabilities, and its scale
MEASURES = (
    (GUESSED, baselines.accuracy, 100.0),
    (BRIER, baselines.brier, 1.0),
    (CALIBRATION, baselines.calibration_error, 1.0),
)


def prediction(training: Sequence[Row], informed: Sequence[Row], estimated: Sequence[Row]) -> list[Statistic]:
    """Return accuracy at 0.5, Brier score and calibration error of the memory's and the baselines' estimates.

    The baselines are trained on the same training kitchens
    (:mod:`sim_eval.baselines`); all are measured on the test objects.
    """
    actual = [a for _, a in outcomes(informed, estimated)]
    probabilities = estimates(training, informed, estimated)
    thesis = {(GUESSED, "memory"): THESIS_TABLE_7_3[(INFORMED, "Correctly guessed success assuming threshold 0.5 (%)")]}
    lines = []
    for measure, score, scale in MEASURES:
        for name in PREDICTORS:
            value = scale * score(probabilities[name], actual) if actual else None
            lines.append(Statistic(PREDICTION, f"{measure}: {name}", value, thesis.get((measure, name)), len(actual)))
    return lines


#: The lines of every predictor on all test objects pooled, and comparing the memory with each baseline on them.
POOLED = "Success prediction, all seeds' test objects pooled (bootstrap 95 % interval)"
PAIRED = "Success prediction, memory - baseline, paired by object (bootstrap 95 % interval)"
BOOTSTRAP_REPLICATES = 2000


def _resampled(groups: Sequence[np.ndarray], n: int, rng: np.random.Generator) -> np.ndarray:
    """Return how often each of ``n`` objects is drawn in every bootstrap replicate (one row each).

    Each replicate draws as many objects from every stratum (``groups``) as it
    has, with replacement.  Counts rather than the drawn indices make every
    replicate's score one matrix product.
    """
    counts = np.zeros((BOOTSTRAP_REPLICATES, n))
    rows = np.arange(BOOTSTRAP_REPLICATES)[:, None] * n
    for g in groups:
        drawn = rng.choice(g, size=(BOOTSTRAP_REPLICATES, len(g)))
        counts += np.bincount((drawn + rows).ravel(), minlength=counts.size).reshape(counts.shape)
    return counts


def _calibration_errors(p: np.ndarray, y: np.ndarray, counts: np.ndarray, bins: int = 10) -> np.ndarray:
    """Return the calibration error of every bootstrap replicate (rows of ``counts``), vectorised.

    A bin adds its objects times |mean estimate - mean observed|, over all
    objects: |sum of its estimates - sum of its outcomes| / objects.
    """
    member = np.eye(bins)[np.minimum((p * bins).astype(int), bins - 1)]
    estimated, observed = counts @ (member * p[:, None]), counts @ (member * y[:, None])
    return np.abs(estimated - observed).sum(axis=1) / counts.shape[1]


def paired_differences(
    probabilities: Mapping[str, Sequence[float]], actual: Sequence[bool], strata: Sequence[int], seed: int = 0
) -> list[Summary]:
    """Return every predictor's measures on the pooled test objects, and the memory's differences from the baselines.

    A difference is memory - baseline for every baseline and measure on the
    same objects.  Each line has a percentile bootstrap interval: objects are
    resampled with replacement within each stratum (seed), the same objects
    for all predictors.
    """
    y = np.asarray(actual, float)
    groups = [np.flatnonzero(np.asarray(strata) == s) for s in sorted(set(strata))]
    rng = np.random.default_rng(seed)
    counts = _resampled(groups, len(y), rng) if len(y) else None
    lines, paired = [], []
    for measure, score, scale in MEASURES:
        replicated = {}
        for name in PREDICTORS:
            p = np.asarray(probabilities[name], float)
            if counts is None:
                lines.append(Summary(POOLED, f"{measure}: {name}", None, None, None, len(groups), 0, None))
                continue
            replicated[name] = scale * _replicates(score, p, y, counts)
            low, high = np.percentile(replicated[name], [2.5, 97.5])
            value = scale * score(p.tolist(), (y > 0.5).tolist())
            lines.append(
                Summary(POOLED, f"{measure}: {name}", value, float(low), float(high), len(groups), len(y), None)
            )
        for name in PREDICTORS[1:]:
            metric = f"{measure}: memory - {name}"
            if counts is None:
                paired.append(Summary(PAIRED, metric, None, None, None, len(groups), 0, None))
                continue
            memory, other = (np.asarray(probabilities[n], float) for n in ("memory", name))
            actual = (y > 0.5).tolist()
            difference = scale * (score(memory.tolist(), actual) - score(other.tolist(), actual))
            low, high = np.percentile(replicated["memory"] - replicated[name], [2.5, 97.5])
            paired.append(
                Summary(PAIRED, metric, float(difference), float(low), float(high), len(groups), len(y), None)
            )
    return lines + paired


def _replicates(score, p: np.ndarray, y: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """``score`` of ``p`` on every bootstrap replicate (rows of ``counts``, :func:`_resampled`)."""
    if score is baselines.calibration_error:
        return _calibration_errors(p, y, counts)
    if score is baselines.brier:
        return counts @ ((p - y) ** 2) / counts.shape[1]
    return counts @ ((p >= THRESHOLD) == (y > 0.5)).astype(float) / counts.shape[1]


def verdict(lines: Sequence[Summary], baseline: str = "frequency per location") -> str:
    """One sentence on the memory's Brier score beside ``baseline``'s, as the paired interval allows."""
    line = next(s for s in lines if s.metric == f"{BRIER}: memory - {baseline}")
    if line.mean is None or line.low is None or line.high is None:
        return f"No test objects: nothing to say about the memory beside the {baseline}."
    figure = f"Brier score difference {line.mean:+.3f}, 95 % interval [{line.low:+.3f}, {line.high:+.3f}]"
    if line.high < 0:
        words = f"the memory's success estimates are better than the {baseline}'s"
    elif line.low > 0:
        words = f"the memory's success estimates are worse than the {baseline}'s"
    else:
        words = f"these {line.objects} test objects cannot tell the memory's success estimates from the {baseline}'s"
    return f"Verdict: {words} ({figure})."


def ceilings(objects: Sequence[tuple[str, str, bool]], seeds: int) -> list[Summary]:
    """Return the designator-only ceilings (:mod:`sim_eval.baselines`) on the pooled test objects of all seeds.

    Each comes with its 95 % (Wilson) interval.
    """
    lines = []
    for metric, share in (
        ("Designator-only ceiling, leave-one-out (%)", baselines.ceiling_leave_one_out),
        ("Designator-only ceiling, in sample (%)", baselines.ceiling_in_sample),
    ):
        if not objects:
            lines.append(Summary(PREDICTION, metric, None, None, None, 0, 0, None))
            continue
        value = share(objects)
        ci = stats.binomtest(round(value * len(objects)), len(objects)).proportion_ci(method="wilson")
        lines.append(Summary(PREDICTION, metric, 100 * value, 100 * ci.low, 100 * ci.high, seeds, len(objects), None))
    return lines
