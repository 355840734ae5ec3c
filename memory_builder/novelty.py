"""Which episodes are new to a memory: the one rule every place that asks uses (beyond the thesis).

An episode is learned once.  It repeats a learned one if it has the same
content hash (the same bytes, or for a NEEM the same content in any form) or
records the same robot run (:mod:`run_identity`: the same task names and
times, whatever else was edited).  :class:`Known` holds what a memory (and a
batch, as it goes) has learned, and answers for the summing of counts while
episodes are read (:mod:`running_counts`), the decision under the lock
(:func:`memory_builder.learning.learn_sources`), ``Memory.add_episodes`` and
``merge``.

>>> from memory_builder.memory import EpisodeRecord
>>> known = Known.of([EpisodeRecord("h1", "a/log.owl", 1, 1, 1, 0, run="r1")])
>>> known.repeat_of(EpisodeRecord("h2", "b/log.owl", 1, 1, 1, 0, run="r1"))
'a/log.owl'
>>> known.repeat_of(EpisodeRecord("h3", "c/log.owl", 1, 1, 1, 0, run="r3")) is None
True
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Protocol


class EpisodeRecord(Protocol):
    """What the rule reads of an episode record (:class:`memory_builder.memory.EpisodeRecord`)."""

    @property
    def hash(self) -> str:
        """The episode's content hash."""
        ...

    @property
    def source(self) -> str:
        """Where the episode was learned from."""
        ...

    @property
    def run(self) -> str:
        """The episode's robot run identity (empty if it has none)."""
        ...


@dataclass
class Known:
    """Learned episodes: content hash -> source, robot run -> source."""

    hashes: dict[str, str] = field(default_factory=dict)
    runs: dict[str, str] = field(default_factory=dict)

    @classmethod
    def of(cls, records: Iterable[EpisodeRecord]) -> Known:
        """Return the episodes of ``records`` as learned ones."""
        known = cls()
        for record in records:
            known.add(record)
        return known

    def repeat_of(self, record: EpisodeRecord) -> str | None:
        """Return the source of the learned episode ``record`` repeats; None if it is new."""
        found = self.hashes.get(record.hash)
        if found is None and record.run:
            found = self.runs.get(record.run)
        return found

    def add(self, record: EpisodeRecord) -> None:
        """Count ``record`` as learned (a record without a run identity adds no run)."""
        self.hashes.setdefault(record.hash, record.source)
        if record.run:
            self.runs.setdefault(record.run, record.source)

    def notice(self, record: EpisodeRecord) -> str | None:
        """Return what a user is told about a repeat (None for the same file learned again)."""
        if record.hash not in self.hashes:
            return (
                f"{record.source}: the same robot run as {self.runs[record.run]} (the same task names and "
                "times; other bytes, edits or designator documents), learned already: not learned again. "
                "To learn the run with other documents, learn its episodes into a new memory"
            )
        if self.hashes[record.hash] != record.source:
            return (
                f"{record.source}: the same episode as {self.hashes[record.hash]} (another copy, or another "
                "form of one NEEM), learned already: not learned again"
            )
        return None
