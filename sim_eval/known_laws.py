"""Success under known laws: how close each predictor gets to the true probability.

The simulation's kitchens decide success by physics, so nobody knows the true
probability of a displacement.  Here the outcome of every goal is drawn from
a known law over its designator, so a predictor's error can be measured
against the truth itself: the *mean squared error to the true probability*
over fresh test designators, which is the expected Brier score minus the
Bayes limit.  Every designator is an object with a type (6 values), a colour
(4), a material (3), a location it stands on (5) and a distance (a number
between 0 and 2, three decimals, as CRAM logs write them); each law ignores
some of them:

* ``type``: the type decides;
* ``location``: the location decides;
* ``interaction``: type and location together, not additively;
* ``additive``: the logit is a sum over type, location and colour;
* ``constant``: 70 % whatever the designator;
* ``threshold``: the distance decides, 85 % below 0.8, 30 % above.

The material never matters.  Training goals are written in the CRAM log
format (:func:`memory_builder.log_writer.write_goals`), learned with the real
:func:`memory_builder.learn` in each weight mode and asked through
:meth:`queries.RobotMemory.success_probability`; the baselines are trained
on the same goals: Laplace tables per property, per pair of properties and
overall, and scikit-learn's decision tree, logistic regression and
histogram gradient boosting on one-hot properties (the distance as a
number), their parameters chosen by 5-fold cross-validation on the training
goals.  ``benchmarks/generalisation.py`` runs the learning curves.

    >>> import numpy as np
    >>> sample = draw(np.random.default_rng(0), 3)
    >>> [round(float(p), 2) for p in LAWS["constant"](sample)]
    [0.7, 0.7, 0.7]
"""

from __future__ import annotations

import itertools
import math
import tempfile
from collections import Counter
from collections.abc import Callable, Hashable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from memory_builder.designator import Designator

TASK, GOAL = "ACHIEVE", [["OBJECT-IN-HAND", "?OBJ"]]
GOAL_PATTERN, PARAMETER = "OBJECT-IN-HAND ?OBJ", "?OBJ"
FAILURE = "CRAM-PLAN-FAILURES:MANIPULATION-FAILED"
#: the categorical properties and their values
VALUES: dict[str, tuple[str, ...]] = {
    "TYPE": ("MUG", "CUP", "BOWL", "PLATE", "SPOON", "POT"),
    "COLOR": ("RED", "GREEN", "BLUE", "WHITE"),
    "MATERIAL": ("CERAMIC", "PLASTIC", "METAL"),
    "ON": ("counter", "table", "shelf", "drawer", "sink"),
}
CATEGORICAL = tuple(VALUES)
NUMERIC = "DISTANCE"

Sample = dict[str, np.ndarray]  #: property -> value indices (or distances) of each designator


def draw(rng: np.random.Generator, n: int) -> Sample:
    """``n`` designators, each property drawn uniformly."""
    sample = {key: rng.integers(0, len(values), n) for key, values in VALUES.items()}
    sample[NUMERIC] = np.round(rng.uniform(0.0, 2.0, n), 3)
    return sample


def _logistic(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


_TYPE = np.array([2.0, -1.5, 0.5, 1.0, -0.5, 0.0])
_LOCATION = np.array([1.2, -1.2, 0.3, 2.0, -0.8])
_COLOUR = np.array([0.8, -0.4, 0.0, -1.0])
_TABLE = np.array(
    [
        [0.9, 0.2, 0.5, 0.7, 0.3],
        [0.2, 0.9, 0.4, 0.6, 0.8],
        [0.5, 0.5, 0.9, 0.1, 0.6],
        [0.8, 0.3, 0.2, 0.9, 0.4],
        [0.3, 0.7, 0.6, 0.2, 0.9],
        [0.6, 0.4, 0.8, 0.5, 0.1],
    ]
)
#: law -> the true success probability of each designator of a sample
LAWS: dict[str, Callable[[Sample], np.ndarray]] = {
    "type": lambda s: _logistic(_TYPE[s["TYPE"]]),
    "location": lambda s: _logistic(_LOCATION[s["ON"]]),
    "interaction": lambda s: _TABLE[s["TYPE"], s["ON"]],
    "additive": lambda s: _logistic(0.3 * _TYPE[s["TYPE"]] + 0.6 * _LOCATION[s["ON"]] + _COLOUR[s["COLOR"]]),
    "constant": lambda s: np.full(len(s["TYPE"]), 0.7),
    "threshold": lambda s: np.where(s[NUMERIC] < 0.8, 0.85, 0.3),
}


def designator(sample: Sample, i: int) -> Designator:
    """Return the ``i``-th designator of a sample in CRAM's form."""
    location = Designator("location", (("ON", VALUES["ON"][sample["ON"][i]]),))
    return Designator(
        "object",
        (
            ("TYPE", VALUES["TYPE"][sample["TYPE"][i]]),
            ("COLOR", VALUES["COLOR"][sample["COLOR"][i]]),
            ("MATERIAL", VALUES["MATERIAL"][sample["MATERIAL"][i]]),
            ("AT", location),
            (NUMERIC, f"{sample[NUMERIC][i]:.3f}"),
        ),
    )


# -- baselines ------------------------------------------------------------------------


def _laplace(train: Sequence[Hashable], outcomes: np.ndarray, test: Sequence[Hashable]) -> np.ndarray:
    successes: Counter = Counter()
    tries: Counter = Counter()
    for key, y in zip(train, outcomes):
        successes[key] += int(y)
        tries[key] += 1
    return np.array([(successes[k] + 1) / (tries[k] + 2) for k in test])


def _columns(sample: Sample) -> list[list]:
    return [sample[k].tolist() for k in CATEGORICAL] + [sample[NUMERIC].tolist()]


def laplace_tables(train: Sample, outcomes: np.ndarray, test: Sample) -> dict[str, np.ndarray]:
    """Laplace-smoothed success shares per property, per pair of properties, and overall."""
    keys = (*CATEGORICAL, NUMERIC)
    out = {f"Laplace {k}": _laplace(train[k].tolist(), outcomes, test[k].tolist()) for k in keys}
    for a, b in itertools.combinations(keys, 2):
        out[f"Laplace {a} x {b}"] = _laplace(
            list(zip(train[a].tolist(), train[b].tolist())), outcomes, list(zip(test[a].tolist(), test[b].tolist()))
        )
    out["Laplace overall"] = np.full(len(test[NUMERIC]), (outcomes.sum() + 1) / (len(outcomes) + 2))
    return out


def _features(sample: Sample) -> np.ndarray:
    """One-hot categorical properties and the distance as a number."""
    blocks = [np.eye(len(VALUES[k]))[sample[k]] for k in CATEGORICAL]
    return np.hstack([*blocks, sample[NUMERIC][:, None]])


def learners(train: Sample, outcomes: np.ndarray, test: Sample, seed: int = 0) -> dict[str, np.ndarray]:
    """Return the test estimates of scikit-learn's decision tree, logistic regression and gradient boosting.

    Each has its main parameter chosen by 5-fold cross-validation (Brier
    score) on the training goals.
    """
    from sklearn.ensemble import HistGradientBoostingClassifier
    from sklearn.linear_model import LogisticRegressionCV
    from sklearn.model_selection import GridSearchCV
    from sklearn.tree import DecisionTreeClassifier

    x, x_test = _features(train), _features(test)
    if len(set(outcomes.tolist())) < 2:  # one outcome seen: every learner predicts it
        return {name: np.full(len(x_test), float(outcomes[0])) for name in LEARNERS}
    folds = min(5, int(min(outcomes.sum(), len(outcomes) - outcomes.sum())))
    if folds < 2:
        folds = 2
    models = {
        "decision tree": GridSearchCV(
            DecisionTreeClassifier(random_state=seed),
            {"min_samples_leaf": [1, 5, 20, 50]},
            cv=folds,
            scoring="neg_brier_score",
        ),
        "logistic regression": LogisticRegressionCV(
            Cs=8, cv=folds, scoring="neg_brier_score", max_iter=2000, l1_ratios=(0.0,), use_legacy_attributes=False
        ),
        "gradient boosting": GridSearchCV(
            HistGradientBoostingClassifier(random_state=seed),
            {"max_leaf_nodes": [3, 15]},
            cv=folds,
            scoring="neg_brier_score",
        ),
    }
    out = {}
    for name, model in models.items():
        model.fit(x, outcomes)
        out[name] = model.predict_proba(x_test)[:, 1]
    return out


LEARNERS = ("decision tree", "logistic regression", "gradient boosting")


# -- the memory -------------------------------------------------------------------------


def _answer_key(memory, d: Designator) -> tuple:
    """Return what the memory's answer for ``d`` depends on: its properties as the formulas name them.

    A value no formula names stands for every such value (no formula can be
    true of it, so it changes no probability).
    """
    known = memory.task_view.index.properties()
    return tuple(p if p in known else (p[0], None) for p in memory._flat(d))


def memory_estimates(train: Sample, outcomes: np.ndarray, test: Sample, modes: Sequence[str], seed: int = 0):
    """Return the memory's success estimates of the test designators in each weight mode.

    The training goals are written as one CRAM episode, learned, then asked
    (once per distinct answer, :func:`_answer_key`).
    """
    from memory_builder import learn
    from memory_builder.log_writer import Goal, write_goals
    from queries import RobotMemory

    goals = [
        Goal(GOAL, {PARAMETER: designator(train, i)}, None if outcomes[i] else FAILURE) for i in range(len(outcomes))
    ]
    test_designators = [designator(test, i) for i in range(len(test[NUMERIC]))]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        write_goals(Path(tmp) / "episode", goals, seed=seed)
        memory_dir = Path(tmp) / "memory"
        for i, mode in enumerate(modes):  # the episode is read once; then the memory switches its weights
            learn([Path(tmp) / "episode"] if i == 0 else [], memory_dir, weights=mode, jobs=1)
            memory = RobotMemory(memory_dir)
            answers: dict[tuple, float] = {}
            estimates = []
            for d in test_designators:
                key = _answer_key(memory, d)
                if key not in answers:
                    answers[key] = memory.success_probability(TASK, GOAL_PATTERN, {PARAMETER: d}).success
                estimates.append(answers[key])
            out[f"memory, {mode}"] = np.array(estimates)
    return out


@dataclass(frozen=True)
class Point:
    """One predictor's error at one law and training size, over the replicates."""

    law: str
    goals: int
    predictor: str
    mse: float  #: mean squared error to the true probability, averaged over the replicates
    spread: float  #: the replicates' standard deviation of it


def evaluate(
    law: str,
    goals: int,
    tests: int,
    replicates: int,
    modes: Sequence[str],
    seed: int = 0,
) -> list[Point]:
    """Every predictor's error to the truth for ``law`` after ``goals`` training goals."""
    errors: dict[str, list[float]] = {}
    for r in range(replicates):
        rng = np.random.default_rng([seed, goals, r, sorted(LAWS).index(law)])
        train, test = draw(rng, goals), draw(rng, tests)
        truth = LAWS[law](test)
        outcomes = (rng.uniform(size=goals) < LAWS[law](train)).astype(int)
        found: Mapping[str, np.ndarray] = {
            **memory_estimates(train, outcomes, test, modes, seed=r),
            **laplace_tables(train, outcomes, test),
            **learners(train, outcomes, test, seed=r),
        }
        for name, estimate in found.items():
            errors.setdefault(name, []).append(float(np.mean((estimate - truth) ** 2)))
    return [
        Point(law, goals, name, float(np.mean(v)), float(np.std(v, ddof=1)) if len(v) > 1 else math.nan)
        for name, v in errors.items()
    ]
