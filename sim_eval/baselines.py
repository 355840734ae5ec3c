"""What else could guess a displacement's success: baselines and the designator-only ceiling.

The memory's success estimate (thesis table 7.3, "correctly guessed success")
means little without a yardstick.  The test objects' designators say only an
object's type and location (and a dummy property that carries nothing), so:

* :func:`ceiling_in_sample` -- no predictor that sees only (type, location)
  can be right more often on these objects than the majority outcome of each
  (type, location) cell: an upper bound;
* :func:`ceiling_leave_one_out` -- the same predicted for each object from the
  *other* objects of its cell (the pooled majority where it is alone): what
  such a predictor reaches without seeing the answer;
* baselines trained on the training kitchens' outcomes (the episodes the
  memory learned, read from ``training.csv``): :func:`majority` (always the
  training majority, with its share as probability), :func:`frequency` (the
  success share of the (type, location) cell with Laplace smoothing),
  :func:`location_frequency` (the same for the location alone) and
  :func:`decision_tree` (scikit-learn's CART on the one-hot type and location,
  in the spirit of the decision trees of Winkler and Beetz 2015, thesis
  reference WB15).

Every predictor gives probabilities; :func:`accuracy` binarises at 0.5 like
table 7.3 and :func:`brier` scores the probabilities themselves.

>>> train = [("mug", "sink", True), ("mug", "sink", True), ("mug", "sink", False), ("pot", "oven", False)]
>>> frequency(train)([("mug", "sink"), ("pot", "oven"), ("cup", "sink")])
[0.6, 0.333..., 0.5]
>>> location_frequency(train)([("mug", "sink"), ("cup", "sink")])
[0.6, 0.6]
>>> accuracy([0.6, 0.3], [True, True]), round(brier([0.6, 0.3], [True, True]), 6)
(0.5, 0.325)
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence

import numpy as np

THRESHOLD = 0.5
Cell = tuple[str, str]  #: (object type, location name)
Example = tuple[str, str, bool]  #: (object type, location name, success)
Predictor = Callable[[Sequence[Cell]], list[float]]


def accuracy(probabilities: Sequence[float], actual: Sequence[bool]) -> float:
    """Return the share of objects whose probability, binarised at 0.5 (0.5 and above: success), is right."""
    return float(np.mean([(p >= THRESHOLD) == a for p, a in zip(probabilities, actual, strict=True)]))


def brier(probabilities: Sequence[float], actual: Sequence[bool]) -> float:
    """Return the mean squared difference between probability and outcome (0 is perfect, 0.25 a coin)."""
    p = np.asarray(probabilities, dtype=float)
    return float(np.mean((p - np.asarray(actual, dtype=float)) ** 2))


def reliability(probabilities: Sequence[float], actual: Sequence[bool], bins: int = 10) -> list[dict[str, float]]:
    """Estimated against observed success in ``bins`` equal bins of the estimate (empty bins left out).

    >>> reliability([0.05, 0.95, 0.97], [False, True, False], bins=2)
    [{'low': 0.0, 'high': 0.5, 'estimated': 0.05, 'observed': 0.0, 'objects': 1}, \
{'low': 0.5, 'high': 1.0, 'estimated': 0.96, 'observed': 0.5, 'objects': 2}]
    """
    estimates = np.asarray(probabilities, dtype=float)
    observed = np.asarray(actual, dtype=float)
    index = np.minimum((estimates * bins).astype(int), bins - 1)
    table = []
    for b in range(bins):
        chosen = index == b
        if chosen.any():
            table.append(
                {
                    "low": b / bins,
                    "high": (b + 1) / bins,
                    "estimated": round(float(estimates[chosen].mean()), 6),
                    "observed": round(float(observed[chosen].mean()), 6),
                    "objects": int(chosen.sum()),
                }
            )
    return table


def calibration_error(probabilities: Sequence[float], actual: Sequence[bool], bins: int = 10) -> float:
    """Return the expected calibration error of the probabilities.

    That is the objects' mean distance between a bin's estimate and its
    observed success (0 is a diagonal reliability diagram).

    >>> round(calibration_error([0.05, 0.95, 0.97], [False, True, False], bins=2), 4)
    0.3233
    """
    table = reliability(probabilities, actual, bins)
    total = sum(row["objects"] for row in table)
    return sum(row["objects"] * abs(row["estimated"] - row["observed"]) for row in table) / total


def majority(train: Sequence[Example]) -> Predictor:
    """Every object gets the training share of successes."""
    share = float(np.mean([s for _, _, s in train])) if train else THRESHOLD
    return lambda cells: [share] * len(cells)


def frequency(train: Sequence[Example]) -> Predictor:
    """Return a predictor of the (type, location) cell's success share with Laplace smoothing: (s + 1) / (n + 2)."""
    successes: Counter[Cell] = Counter()
    counts: Counter[Cell] = Counter()
    for t, loc, s in train:
        counts[(t, loc)] += 1
        successes[(t, loc)] += s
    return lambda cells: [(successes[c] + 1) / (counts[c] + 2) for c in cells]


def location_frequency(train: Sequence[Example]) -> Predictor:
    """Return a predictor of the location's success share with Laplace smoothing, whatever the type."""
    by_location = frequency([("", loc, s) for _, loc, s in train])
    return lambda cells: by_location([("", loc) for _, loc in cells])


def decision_tree(train: Sequence[Example], min_samples_leaf: int = 3) -> Predictor:
    """Return a predictor from a CART decision tree on the one-hot encoded type and location (scikit-learn)."""
    from sklearn.preprocessing import OneHotEncoder
    from sklearn.tree import DecisionTreeClassifier

    labels = [s for _, _, s in train]
    if len(set(labels)) < 2:  # one class only: the tree would have no second column
        return majority(train)
    encoder = OneHotEncoder(handle_unknown="ignore")
    features = encoder.fit_transform([[t, loc] for t, loc, _ in train])
    tree = DecisionTreeClassifier(min_samples_leaf=min_samples_leaf, random_state=0).fit(features, labels)
    column = list(tree.classes_).index(True)
    return lambda cells: [float(p) for p in tree.predict_proba(encoder.transform([list(c) for c in cells]))[:, column]]


def ceiling_in_sample(objects: Sequence[Example]) -> float:
    """Return the accuracy of each (type, location) cell's own majority outcome on ``objects``.

    No predictor from these properties can do better on ``objects``.
    """
    cells: dict[Cell, list[bool]] = {}
    for t, loc, s in objects:
        cells.setdefault((t, loc), []).append(s)
    return sum(max(sum(v), len(v) - sum(v)) for v in cells.values()) / len(objects)


def ceiling_leave_one_out(objects: Sequence[Example]) -> float:
    """Return the share of objects that the majority of the other objects of their cell predicts right.

    Ties count as success; an object whose cell has no other object is
    predicted by the majority of all other objects.
    """
    size: Counter[Cell] = Counter((t, loc) for t, loc, _ in objects)
    wins: Counter[Cell] = Counter((t, loc) for t, loc, s in objects if s)
    successes = sum(wins.values())
    right = 0
    for t, loc, s in objects:
        others, won = size[(t, loc)] - 1, wins[(t, loc)] - s
        share = won / others if others else (successes - s) / (len(objects) - 1)
        right += (share >= THRESHOLD) == s
    return right / len(objects)
