"""Numbers as intervals: supervised bins for numeric property values (beyond the thesis).

The final design (thesis 4.6) treats every value as a symbol, so a distance of
``0.635`` the memory has never seen says nothing, although ``0.64`` has been
seen a hundred times (thesis section 8 names this as open and suggests
clustering).  Under the back-off weights (:mod:`memory_builder.backoff`) a
property key whose values all parse as numbers, with at least two distinct
ones, has its values replaced by intervals cut where the outcomes change:
the minimum description length criterion of Fayyad and Irani (1993,
"Multi-interval discretization of continuous-valued attributes for
classification learning", IJCAI), applied recursively to the values of the
key over all learned tasks, with the task's goal and outcome as its class.
A key on which the outcomes do not depend gets a single interval, ``any
number``: the property then tells nothing, as it should.  Intervals are
written with characters pracmln constants take as they are: ``< 0.8``,
``>= 0.8 and < 1.5``, ``>= 1.5``.

Bins are a function of the multiset of learned (value, goal, outcome)
triples only, so they do not depend on the order in which episodes arrived;
the memory re-derives them from its task examples on every save, keeps them
in ``memory.json`` and applies them to the evidence of every question, so a
number never seen falls into the interval of its neighbours.
``<hard coded pose>`` and pose texts are not numbers and stay as they are.

    >>> cuts = mdl_cuts([0.1, 0.2, 0.3, 0.4, 1.1, 1.2, 1.3, 1.4] * 4, [0, 0, 0, 0, 1, 1, 1, 1] * 4)
    >>> cuts  # the number with fewest decimals between 0.4 and 1.1
    (1.0,)
    >>> Bins({"object.DISTANCE": cuts}).label("object.DISTANCE", "0.635")
    '< 1.0'
"""

from __future__ import annotations

import math
import re
from collections import defaultdict
from collections.abc import Hashable, Iterable, Mapping, Sequence

import numpy as np

from .mln_design import NO_OTHER_PROPERTY, NO_PROPERTY, Property, TasklessFormula

#: A decimal number as logs write them (``0.635``, ``-2``, ``1e-3``); ``nan`` and ``inf`` are not.
_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")
#: The interval of a numeric key without cuts.
ANY_NUMBER = "any number"
#: the placeholders of designators with fewer than two properties (:mod:`memory_builder.training`)
PLACEHOLDERS = frozenset({NO_PROPERTY, NO_OTHER_PROPERTY})


def number(text: str) -> float | None:
    """``text`` as a finite number, or None if it is not one."""
    if not _NUMBER.fullmatch(text.strip()):
        return None
    value = float(text)
    return value if math.isfinite(value) else None


def _entropy(counts: np.ndarray) -> np.ndarray:
    """Entropy in bits of each row of class counts."""
    total = counts.sum(axis=-1, keepdims=True)
    share = np.divide(counts, total, out=np.zeros_like(counts), where=total > 0)
    logs = np.log2(share, out=np.zeros_like(share), where=share > 0)
    return -(share * logs).sum(axis=-1)


def _simple_cut(low: float, high: float) -> float:
    """Return the number with fewest decimals in ``(low, high]``, nearest the middle.

    For example ``0.64`` between ``0.635`` and ``0.641``.
    """
    middle = (low + high) / 2
    for decimals in range(18):
        cut = round(middle, decimals)
        if low < cut <= high:
            return float(cut)
    return high


def mdl_cuts(
    values: Sequence[float], labels: Sequence[Hashable], weights: Sequence[float] | None = None
) -> tuple[float, ...]:
    """Return the sorted cut points of Fayyad and Irani's MDL discretisation of ``values``.

    The instances have class ``labels``, each counted ``weights`` times.
    A value below a cut falls into the interval before it.
    """
    if len(values) < 2:
        return ()
    codes = {label: i for i, label in enumerate(sorted(set(labels), key=repr))}
    order = np.argsort(np.asarray(values, float), kind="stable")
    x = np.asarray(values, float)[order]
    y = np.array([codes[label] for label in labels])[order]
    w = np.ones(len(x)) if weights is None else np.asarray(weights, float)[order]
    onehot = np.zeros((len(x), len(codes)))
    onehot[np.arange(len(x)), y] = w
    cuts: list[float] = []
    stack = [(0, len(x))]
    while stack:
        low, high = stack.pop()
        boundaries = np.nonzero(x[low + 1 : high] != x[low : high - 1])[0]  # split after low + b
        if len(boundaries) == 0:
            continue
        cumulative = np.cumsum(onehot[low:high], axis=0)
        total = cumulative[-1]
        n = float(total.sum())
        left = cumulative[boundaries]
        right = total - left
        whole = float(_entropy(total))
        split = (left.sum(axis=1) * _entropy(left) + right.sum(axis=1) * _entropy(right)) / n
        best = int(np.argmin(split))  # the first of equal splits: the lowest cut
        classes = [int((part > 0).sum()) for part in (total, left[best], right[best])]
        delta = math.log2(3 ** classes[0] - 2) - (
            classes[0] * whole - classes[1] * float(_entropy(left[best])) - classes[2] * float(_entropy(right[best]))
        )
        if n <= 1 or whole - split[best] <= (math.log2(n - 1) + delta) / n:
            continue
        at = low + int(boundaries[best]) + 1
        cuts.append(_simple_cut(float(x[at - 1]), float(x[at])))
        stack += [(low, at), (at, high)]
    return tuple(sorted(cuts))


def _text(value: float) -> str:
    return repr(value)


class Bins:
    """The cut points of every numeric key (key -> sorted cuts).

    A key with no cuts has the one interval :data:`ANY_NUMBER`.
    """

    def __init__(self, cuts: Mapping[str, Sequence[float]] | None = None) -> None:
        self.cuts: dict[str, tuple[float, ...]] = {k: tuple(v) for k, v in sorted((cuts or {}).items())}

    def __bool__(self) -> bool:
        """Return whether there is any numeric key."""
        return bool(self.cuts)

    def __eq__(self, other: object) -> bool:
        """Return whether ``other`` is a :class:`Bins` with the same cuts."""
        return isinstance(other, Bins) and self.cuts == other.cuts

    def __repr__(self) -> str:
        """Return the bins as ``Bins({key: cuts})``."""
        return f"Bins({self.cuts!r})"

    def label(self, key: str, value: str) -> str:
        """Return the interval ``value`` falls into (``value`` itself if it is not binned).

        ``value`` itself is returned if ``key`` is not numeric or ``value`` is not a number.
        """
        cuts = self.cuts.get(key)
        x = None if cuts is None else number(value)
        if cuts is None or x is None:
            return value
        i = int(np.searchsorted(cuts, x, side="right"))
        if not cuts:
            return ANY_NUMBER
        if i == 0:
            return f"< {_text(cuts[0])}"
        if i == len(cuts):
            return f">= {_text(cuts[-1])}"
        return f">= {_text(cuts[i - 1])} and < {_text(cuts[i])}"

    def prop(self, prop: Property) -> Property:
        """Return a property with its value binned (:meth:`label`)."""
        key, value = prop
        return key, self.label(key, value)

    def properties(self, properties: Iterable[Property]) -> tuple[Property, ...]:
        """Return flattened properties with numbers binned.

        A property binned into one already there is left out (a designator names a property once).
        """
        if not self.cuts:
            return tuple(dict.fromkeys(properties))
        return tuple(dict.fromkeys(self.prop(p) for p in properties))

    def pair(self, pair: TasklessFormula) -> TasklessFormula | None:
        """Return a property pair with numbers binned, canonical; None if both fall into one interval."""
        if not self.cuts or (pair.first[0] not in self.cuts and pair.second[0] not in self.cuts):
            return pair if pair.first != pair.second else None
        first, second = self.prop(pair.first), self.prop(pair.second)
        if first == second:
            return None
        return TasklessFormula(*sorted((first, second)))

    def counts(self, counts: Mapping) -> Mapping:
        """Return counts keyed by formulas with a property pair, summed over the pairs that bin alike.

        The formulas are ``TaskFormula`` or ``TasklessFormula``; the same mapping
        is returned when there is nothing to bin.
        """
        if not self.cuts:
            return counts
        out: dict = defaultdict(int)
        for formula, n in counts.items():
            pair = self.pair(formula.properties if hasattr(formula, "properties") else formula)
            if pair is not None:
                out[formula._replace(properties=pair) if hasattr(formula, "properties") else pair] += n
        return dict(out)

    def rows(self) -> list[list]:
        """As stored in ``memory.json``: ``[key, [cut, ...]]`` per key."""
        return [[key, list(cuts)] for key, cuts in self.cuts.items()]

    @classmethod
    def from_rows(cls, rows: Iterable[Sequence]) -> Bins:
        """Return the bins of :meth:`rows`.

        ValueError if a key repeats or its cuts are not increasing and finite.
        """
        cuts: dict[str, tuple[float, ...]] = {}
        for key, values in rows:
            points = tuple(float(c) for c in values)
            if key in cuts:
                raise ValueError(f"the key {key!r} has bins twice")
            if not all(map(math.isfinite, points)) or any(a >= b for a, b in zip(points, points[1:])):
                raise ValueError(f"the cuts of {key!r} are not increasing finite numbers")
            cuts[key] = points
        return cls(cuts)


def derive(observations: Mapping[tuple[str, str, Hashable], int]) -> Bins:
    """Return the bins of every numeric key from ``(key, value, class) -> count``.

    A key is numeric if all its values are numbers and at least two differ.
    """
    by_key: dict[str, list[tuple[float | None, Hashable, int]]] = defaultdict(list)
    for (key, value, label), n in observations.items():
        by_key[key].append((number(value), label, n))
    cuts = {}
    for key, rows in by_key.items():
        if any(x is None for x, _, _ in rows) or len({x for x, _, _ in rows}) < 2:
            continue
        ordered = sorted(((x, c, n) for x, c, n in rows if x is not None), key=lambda r: (r[0], repr(r[1])))
        cuts[key] = mdl_cuts([x for x, _, _ in ordered], [c for _, c, _ in ordered], [n for _, _, n in ordered])
    return Bins(cuts)
