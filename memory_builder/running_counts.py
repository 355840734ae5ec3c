"""Summing episodes' counts while they are read (beyond the thesis).

:func:`memory_builder.learning.learn_sources` reads every episode before it
locks the memory, so that bad input never changes it.  Keeping each
episode's counts until then made a call's memory grow with its episodes,
while the memory learned from them may hold a few hundred formulas (with
every designator file's documents, which the reader no longer keeps either:
903 MB for 2,000 generated episodes, 188 MB now; docs/fleet.md).  Instead,
each episode read is added at once to one total if it is new: neither its
content hash nor its robot run (:mod:`memory_builder.novelty`) is in the
memory as it was when learning began, nor earlier in the batch.  Only the
total is kept.

Under the lock the memory decides again which episodes are new.  Unless
another learner saved episodes in between, that is the same set, and the
total is the answer.  Otherwise the episodes on which the two decisions
differ are read again and added or taken away.

>>> from collections import Counter
>>> from memory_builder.memory import EpisodeRecord
>>> from memory_builder.training import EpisodeCounts
>>> def episode(name, n):
...     return EpisodeResult(EpisodeRecord(name, name, 1, 1, 1, 0, run=name), EpisodeCounts(Counter({"f": n})), [])
>>> total = RunningCounts([EpisodeRecord("old", "old", 1, 1, 1, 0, run="old")])
>>> [total.add(i, e).counts for i, e in enumerate([episode("a", 2), episode("old", 5), episode("b", 3)])]
[None, None, None]
>>> total.fetch([0, 2], reread=lambda positions: []).task
Counter({'f': 5})
>>> total.fetch([2], reread=lambda positions: [episode("a", 2)]).task  # another learner saved "a"
Counter({'f': 3})
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from .memory import EpisodeRecord
from .novelty import Known
from .training import EpisodeCounts


@dataclass
class EpisodeResult:
    """The counts one episode contributes (``counts`` is None once they are summed)."""

    record: EpisodeRecord
    counts: EpisodeCounts | None
    warnings: list[str]
    #: what a user must hear even without ``--verbose``: unresolved designators
    notices: list[str] = field(default_factory=list)
    #: a NEEM's actions not learned: ``(action type, reason, number)``
    dropped: list[tuple[str, str, int]] = field(default_factory=list)


class RunningCounts:
    """The summed counts of a batch's new episodes (:mod:`novelty`), added as they are read."""

    def __init__(self, learned: Iterable[EpisodeRecord]) -> None:
        self._known = Known.of(learned)
        self._summed: set[int] = set()
        self._total = EpisodeCounts()

    def add(self, position: int, result: EpisodeResult) -> EpisodeResult:
        """Add the result at ``position`` if it is new; returns it without its counts."""
        record = result.record
        if self._known.repeat_of(record) is None:
            assert result.counts is not None, "an episode's counts are added once"
            self._total.update(result.counts)
            self._summed.add(position)
        self._known.add(record)
        return dataclasses.replace(result, counts=None)

    def fetch(self, positions: list[int], reread: Callable[[list[int]], list[EpisodeResult]]) -> EpisodeCounts:
        """Return the summed counts of the results at ``positions``.

        ``reread(ps)`` reads the results at ``ps`` again, counts included.
        """
        wanted = set(positions)
        if wanted == self._summed:
            return self._total
        added, taken = EpisodeCounts(), EpisodeCounts()
        for counts, differing in ((added, wanted - self._summed), (taken, self._summed - wanted)):
            for result in reread(sorted(differing)) if differing else ():
                assert result.counts is not None
                counts.update(result.counts)
        total = self._total + added
        # every count taken away was added before, so the differences are counts (Counter drops zeros)
        return EpisodeCounts(total.task - taken.task, total.taskless - taken.taskless, total.examples - taken.examples)
