"""Closed-form weights (thesis 4.3, appendix A, 6.2).

``w = c + ln(count)``.  Appendix A's conditions for this to maximise the log
likelihood are: (1) ``exp(c) >> |X|``, the number of worlds of one training
database's constants and the MLN; (2) every formula occurs in the data;
(3) the formulas are mutually exclusive; (4) each is true in the same number
of worlds; (5) each database has exactly one true ground formula.  (2) holds
because formulas are made from the data only; (3)-(5) hold by the design of
:mod:`memory_builder.training`: every database has the objects Task,
Designator, Property0, Property1, every formula fixes all their atoms (the
predicates are functional), so exactly one formula -- the database's own --
is true in it, with exactly one true grounding, and each formula is true in
exactly 2 worlds (the two ways to assign its two properties to the two
property objects).

(1) is a property of the whole memory: with functional constraints the worlds
of one database are ``|names| * |failures| * |patterns| * |parameter keys| *
(|designators| + 1)^2 * |property keys|^2 * |property values|^2`` (one task,
one designator, two properties).  The constant is chosen as
``ceil(ln |X| + ln(MARGIN))`` so ``exp(c) >= MARGIN * |X|``, and a constant
(also a user's) is accepted as "much larger" when ``exp(c) >= MINIMUM_RATIO * |X|``.
The choice depends only on the memory's domains, which only grow, so it is the
same however the episodes were learned.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass

from .mln_design import TaskFormula, TasklessFormula

MARGIN = 1e6
MINIMUM_RATIO = 1e3
#: The largest constant accepted: weights c + ln(count) must keep ln(count) to
#: about 1e-10 in a double (its spacing at 1e6 is 1.2e-10), so that probabilities
#: stay exact to 1e-9; the chosen constants are 15-50.
MAX_CONSTANT = 1e6


def check_constant(constant: float) -> float:
    """``constant`` as a float if a memory can use it, else ValueError saying why."""
    try:
        value = float(constant)
    except (TypeError, ValueError):
        raise ValueError(f"the constant c must be a number, not {constant!r}") from None
    if not (0 < value <= MAX_CONSTANT):  # also refuses NaN and infinity
        raise ValueError(f"the constant c must be positive, finite and at most {MAX_CONSTANT:g}, not {constant!r}")
    return value


def weight(count: int, constant: float) -> float:
    """Thesis 4.3: ``c + ln(count)``."""
    return constant + math.log(count)


class ClosedFormWeights(Mapping):
    """Formula key -> ``c + ln(count)``, computed when looked up.

    A memory of 100,000 formulas opens without computing them all.
    """

    def __init__(self, counts: Mapping, constant: float) -> None:
        self.counts, self.constant = counts, constant

    def __getitem__(self, formula) -> float:
        """Return the weight ``c + ln(count)`` of ``formula``."""
        return weight(self.counts[formula], self.constant)

    def __iter__(self) -> Iterator:
        """Iterate over the formula keys."""
        return iter(self.counts)

    def __len__(self) -> int:
        """Return the number of formulas."""
        return len(self.counts)


def merge_weight(w1: float, w2: float, constant: float) -> float:
    """Thesis 6.2: ``c + ln(exp(w1 - c) + exp(w2 - c))`` (= adding counts)."""
    return constant + math.log(math.exp(w1 - constant) + math.exp(w2 - constant))


def _pair_domains(pairs: Iterable[TasklessFormula]) -> tuple[int, int]:
    keys, values = set(), set()
    for pair in pairs:
        for key, value in pair:
            keys.add(key)
            values.add(value)
    return len(keys), len(values)


def log_world_count(task_formulas: Iterable[TaskFormula]) -> float:
    """Return ln |X| for one training database of the task MLN (condition 1)."""
    formulas = list(task_formulas)
    if not formulas:
        return 0.0
    keys, values = _pair_domains(f.properties for f in formulas)
    sizes = [
        len({f.name for f in formulas}),
        len({f.failure for f in formulas}),
        len({f.goal_pattern for f in formulas}),
        len({f.parameter for f in formulas}),
    ]
    return sum(map(math.log, sizes)) + 2 * math.log(2) + 2 * math.log(keys) + 2 * math.log(values)


def log_world_count_taskless(pairs: Iterable[TasklessFormula]) -> float:
    """Return ln |X| for one training database of the task-less MLN."""
    keys, values = _pair_domains(pairs)
    return 0.0 if not keys else 2 * math.log(2) + 2 * math.log(keys) + 2 * math.log(values)


def choose_constant(ln_worlds: float) -> float:
    """Return the automatic c: the smallest integer with ``exp(c) >= MARGIN * |X|``."""
    return float(math.ceil(ln_worlds + math.log(MARGIN)))


@dataclass(frozen=True)
class ConstantCheck:
    """Appendix A condition 1 for a constant: ``ratio_ln = c - ln |X|``."""

    constant: float
    ln_worlds: float

    @property
    def ratio_ln(self) -> float:
        """``c - ln |X|``, the log of ``exp(c) / |X|``."""
        return self.constant - self.ln_worlds

    @property
    def ok(self) -> bool:
        """Whether ``exp(c) / |X|`` is at least :data:`MINIMUM_RATIO`."""
        return self.ratio_ln >= math.log(MINIMUM_RATIO)

    def message(self) -> str:
        """Return a one-line report of whether the condition holds, with c, ln |X| and their ratio."""
        verdict = "holds" if self.ok else "VIOLATED"
        return (
            f"appendix A condition exp(c) >> worlds {verdict}: c = {self.constant:g}, "
            f"ln(worlds per training database) = {self.ln_worlds:.2f}, "
            f"exp(c)/worlds = e^{self.ratio_ln:.1f}"
        )
