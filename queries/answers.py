"""What the memory answers, in Python and as JSON (docs/queries.md, "Answers").

One convention for every question:

* a distribution is a list of ``{"value": ..., "probability": ...}``, most
  probable first, ties by value;
* every answer has ``"experience"``: False when no learned formula fits the
  evidence, i.e. the memory has nothing to say (a distribution is then
  empty -- expected objects -- or uniform -- success, where P = 1/|failures|);
* the Python objects have the same fields as the JSON (``to_json()`` is what
  ``robot-memory ... --json`` prints).

    >>> Distribution((("MUG", 0.8), ("BOWL", 0.2))).to_json()
    {'experience': True, 'ranking': [{'value': 'MUG', 'probability': 0.8}, {'value': 'BOWL', 'probability': 0.2}]}
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

from memory_builder.designator import Designator

from .notation import to_cram

#: Probabilities closer than this are equal: the answers are exact to 1e-9.
TIE = 1e-9


def ranking_json(ranking: Iterable[tuple[str, float]]) -> list[dict]:
    """Return (value, probability) pairs as JSON: a list of ``{"value": ..., "probability": ...}``."""
    return [{"value": value, "probability": p} for value, p in ranking]


@dataclass(frozen=True)
class Distribution:
    """Values with probabilities, most probable first."""

    ranking: tuple[tuple[str, float], ...]
    experience: bool = True

    @classmethod
    def of(cls, probabilities: dict, experience: bool = True) -> Distribution:
        """Return the distribution of ``probabilities``, sorted: most probable first, ties by value.

        Probabilities within :data:`TIE` of the first of a run are a tie:
        answers are exact to that, so rounding must not decide an order (nor
        differ between weight modes that give the same answer).
        """
        ordered = sorted(probabilities.items(), key=lambda vp: (-vp[1], vp[0]))
        ranking: list[tuple[str, float]] = []
        start = 0
        while start < len(ordered):
            end = start + 1
            while end < len(ordered) and ordered[start][1] - ordered[end][1] <= TIE:
                end += 1
            ranking += sorted(ordered[start:end])
            start = end
        return cls(tuple(ranking), experience)

    @property
    def best(self) -> str | None:
        """The most probable value (None for an empty distribution)."""
        return self.ranking[0][0] if self.ranking else None

    def probability(self, value: str) -> float:
        """Return the probability of ``value`` (0.0 if absent)."""
        return dict(self.ranking).get(value, 0.0)

    def rank(self, value: str) -> int | None:
        """1-based rank of ``value`` (None if absent)."""
        for i, (v, _) in enumerate(self.ranking, 1):
            if v == value:
                return i
        return None

    def is_uniform(self, tolerance: float = 1e-9) -> bool:
        """Return whether there are two or more values and all their probabilities are within ``tolerance``."""
        probs = [p for _, p in self.ranking]
        return len(probs) > 1 and max(probs) - min(probs) <= tolerance

    def to_json(self) -> dict:
        """Return the distribution as JSON: ``experience`` and ``ranking``."""
        return {"experience": self.experience, "ranking": ranking_json(self.ranking)}


@dataclass(frozen=True)
class SuccessEstimate:
    """P(success) and the distribution over failure names (listing 4.30).

    ``failures`` leaves success out, so its probabilities sum to 1 - success.
    """

    success: float
    failures: Distribution = field(default_factory=lambda: Distribution(()))
    experience: bool = True

    def to_json(self) -> dict:
        """Return the estimate as JSON: ``experience``, ``success`` and ``failures``."""
        return {"experience": self.experience, "success": self.success, "failures": ranking_json(self.failures.ranking)}


@dataclass(frozen=True)
class CompletionStep:
    """One property the completion added, with the probabilities of its key and value.

    P(key) is by completeKey (listing 4.27) and P(value | key) by
    completeValue (listing 4.31).
    """

    key: str
    key_probability: float
    value: str
    value_probability: float

    def to_json(self) -> dict:
        """Return the step as JSON: key, value and their probabilities."""
        return {
            "key": self.key,
            "key_probability": self.key_probability,
            "value": self.value,
            "value_probability": self.value_probability,
        }


@dataclass(frozen=True)
class Completion:
    """A completed designator (thesis 6.3) and the walk that made it.

    ``probability`` is the product of the steps' probabilities (1 for no step).
    """

    designator: Designator
    steps: tuple[CompletionStep, ...] = ()
    experience: bool = True

    @property
    def probability(self) -> float:
        """The product of the steps' key and value probabilities (1 for no step)."""
        return math.prod(s.key_probability * s.value_probability for s in self.steps)

    def to_json(self) -> dict:
        """Return the completion as JSON: the designator in CRAM notation, probability, steps, experience."""
        return {
            "designator": to_cram(self.designator),
            "probability": self.probability,
            "steps": [s.to_json() for s in self.steps],
            "experience": self.experience,
        }
