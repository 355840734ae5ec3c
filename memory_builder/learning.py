"""Learning episodes into a memory (thesis 6.2, figure 6.5).

One episode = one OWL file plus its designator documents.  The pipeline per
episode is read OWL -> task tree -> drop task contexts -> join designators ->
normalise values -> count formula keys; all episodes are read before the
memory is locked, and the memory is only written when every requested
episode has been read (or skipped with a warning, ``on_error="skip"``), so
bad input never changes a memory.  A designator link without a document (or
with conflicting ones) costs only itself: the episode is learned with
everything else and the unresolved links are counted, one warning per
episode; ``strict=True`` skips such episodes instead.  Many episodes are read by worker
processes, one per core (rdflib's RDF/XML parser is most of the time); the
memory is updated in the order the episodes were given, so the result does
not depend on the number of workers.  A new episode's counts are added to one
total as soon as it is read (:mod:`running_counts`), so a batch holds the
counts of its memory, not of every episode.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from tqdm import tqdm

from . import storage
from .designator_reader import DESIGNATOR_COLLECTION, MONGODB_TIMEOUT, MongoSource
from .episode_readers import ClusterReader, EpisodeReader, LocalReader
from .episodes import EpisodeSource, find_episodes
from .errors import MemoryFormatError
from .formula_store import FORMULA_STORE_FILE
from .memory import CALIBRATED, MEMORY_FILE, Memory
from .neem_sources import NeemCollection
from .normalise import DEFAULT_DROPPED_CONTEXTS, dropped_contexts
from .novelty import Known
from .running_counts import EpisodeResult
from .weights import check_constant

PROGRESS_THRESHOLD = 10


class UnresolvedDesignators(UserWarning):
    """An episode was learned without some of its designators (no document, or conflicting ones).

    There is one warning per episode.
    """


@dataclass
class LearnSummary:
    """What one :func:`learn` call did."""

    memory_dir: str
    learned: list[str] = field(default_factory=list)
    already_known: list[str] = field(default_factory=list)
    failed: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    notices: list[str] = field(default_factory=list)
    tasks: int = 0
    databases: int = 0
    unresolved_designators: int = 0
    #: the actions of learned NEEMs that were not learned, with their reason
    dropped_actions: list[dict] = field(default_factory=list)
    stats: dict = field(default_factory=dict)

    def line(self) -> str:
        """Return the one-line summary of the CLI."""
        s = self.stats
        return (
            f"learned {len(self.learned)} episode(s) ({self.tasks} tasks, {self.databases} training "
            f"databases, {self.unresolved_designators} unresolved designator links), "
            f"{len(self.already_known)} already known, {len(self.failed)} skipped; "
            f"memory {self.memory_dir}: {s.get('episodes', 0)} episodes, {s.get('formulas', 0)} formulas, "
            f"c = {s.get('constant', 0):g}"
        )

    def to_json(self) -> dict:
        """Return the summary as one JSON object (``robot-memory learn --json``)."""
        return {
            "memory": self.memory_dir,
            "learned": self.learned,
            "already_known": self.already_known,
            "skipped": [{"episode": source, "problem": problem} for source, problem in self.failed],
            "tasks": self.tasks,
            "training_databases": self.databases,
            "unresolved_designators": self.unresolved_designators,
            "dropped_actions": self.dropped_actions,
            "notices": self.notices,
            "warnings": self.warnings,
            "stats": self.stats,
        }


def _opened(memory_dir: str | Path, weights: str | None, prior_variance: float | None, lock_timeout: float) -> Memory:
    """Return the memory as it is, checked to take the weight mode before any episode is read.

    ValueError if it cannot; a damaged memory: MemoryFormatError.
    """
    try:
        memory = Memory.open_or_create(memory_dir)
    except MemoryFormatError:
        with Memory.lock(memory_dir, lock_timeout):  # or another learner was saving it: look again after it
            memory = Memory.open_or_create(memory_dir)
    if weights is not None:
        memory.set_weights(weights, prior_variance)  # raises, changing nothing on disk, if it cannot
    return memory


def _settings_changed(memory: Memory, memory_dir: str | Path, summary: LearnSummary, options: LearnOptions) -> bool:
    """Bring the locked memory's settings to this call's; return whether that changed it.

    A damaged derived file is regenerated; another task filter is refused.
    """
    changed = not memory.memory_path.exists()
    damaged = memory.damaged()
    if damaged:
        summary.notices.append(
            f"{memory_dir}: {', '.join(damaged)} did not match {MEMORY_FILE} (damaged or edited); regenerated from it"
        )
        changed = True
    elif not changed and not (memory.generation / FORMULA_STORE_FILE).exists():
        summary.notices.append(f"{memory_dir}: saved before {FORMULA_STORE_FILE}, which queries open; written now")
        changed = True
    dropped = options.dropped()
    if memory.dropped_contexts is None:
        memory.dropped_contexts = dropped
    elif memory.dropped_contexts != dropped:
        raise ValueError(
            f"{memory_dir}: the memory drops the task contexts {list(memory.dropped_contexts)}, "
            f"this call {list(dropped)} (e.g. --keep-goal-perform); learn into a new memory"
        )
    if options.constant is not None and options.constant != memory.user_constant:
        memory.user_constant, changed = options.constant, True
    if options.weights is not None and memory.set_weights(options.weights, options.prior_variance):
        changed = True
    return changed


def _chosen(results: list[EpisodeResult], known: Known, summary: LearnSummary) -> list[int]:
    """Return the indices of the results that are new (:mod:`novelty`), each entered in ``summary``.

    The others are noted as already known.
    """
    chosen = []
    for index, result in enumerate(results):
        summary.warnings += result.warnings
        record = result.record
        if known.repeat_of(record) is not None:
            summary.already_known.append(record.source)
            notice = known.notice(record)
            if notice:
                summary.notices.append(notice)
            continue
        known.add(record)
        chosen.append(index)
        summary.learned.append(record.source)
        summary.tasks += record.tasks
        summary.databases += record.databases
        summary.unresolved_designators += record.unresolved
        summary.dropped_actions += [
            {"episode": record.source, "action_type": kind, "reason": reason, "actions": n}
            for kind, reason, n in result.dropped
        ]
        summary.notices += result.notices
        if result.notices:
            warnings.warn("; ".join(result.notices), UnresolvedDesignators, stacklevel=4)
    return chosen


@dataclass(frozen=True)
class LearnOptions:
    """How :func:`learn_sources` learns (checked when made).

    ``constant``: the ``c`` of ``w = c + ln(count)`` (None: chosen);
    ``weights`` (``"backoff"``, ``"closed-form"``, ``"calibrated"``) and
    ``prior_variance`` change the memory's weight mode (None keeps it; a
    prior variance alone means calibrated); ``keep_goal_perform`` and
    ``contexts``: the task contexts dropped (thesis 6.2); ``on_error``:
    ``"skip"`` an unreadable episode or ``"abort"``; ``progress``: a progress
    bar; ``jobs`` worker processes read the episodes (default: one per core),
    or the workers of ``client``'s Dask cluster in ``partitions`` chunks
    (:mod:`memory_builder.fleet`; the memory is the same either way);
    ``strict`` treats an unresolved designator link as an unreadable
    episode; another writer's lock is waited for ``lock_timeout`` seconds.
    """

    constant: float | None = None
    weights: str | None = None
    prior_variance: float | None = None
    keep_goal_perform: bool = False
    on_error: str = "skip"
    progress: bool = False
    contexts: tuple[str, ...] = DEFAULT_DROPPED_CONTEXTS
    jobs: int | None = None
    strict: bool = False
    lock_timeout: float = storage.LOCK_TIMEOUT
    client: Any = None
    partitions: int | None = None

    def __post_init__(self) -> None:
        """Check ``on_error`` and the constant; a prior variance without a weight mode means calibrated weights."""
        if self.on_error not in ("skip", "abort"):
            raise ValueError(f"on_error must be 'skip' or 'abort', not {self.on_error!r}")
        if self.constant is not None:
            object.__setattr__(self, "constant", check_constant(self.constant))
        if self.weights is None and self.prior_variance is not None:
            object.__setattr__(self, "weights", CALIBRATED)

    def reading(self) -> dict:
        """Return the options of :func:`read_episode`."""
        return {"keep_goal_perform": self.keep_goal_perform, "contexts": self.contexts, "strict": self.strict}

    def dropped(self) -> tuple[str, ...]:
        """Return the contexts whose tasks are dropped, sorted (:func:`dropped_contexts`)."""
        return tuple(sorted(dropped_contexts(self.keep_goal_perform, self.contexts)))


def learn_sources(
    sources: list[EpisodeSource], memory_dir: str | Path, options: LearnOptions | None = None, **changes: Any
) -> LearnSummary:
    """Learn explicit sources (designators given per episode, or a MongoDB collection) with ``options``.

    ``options`` is a :class:`LearnOptions`; ``changes`` are fields of it, e.g.
    ``strict=True``.
    """
    options = dataclasses.replace(options or LearnOptions(), **changes)
    learned = _opened(memory_dir, options.weights, options.prior_variance, options.lock_timeout).episodes.values()
    reader: EpisodeReader
    if options.client is None:
        reader = LocalReader(learned, options.jobs)
    else:
        reader = ClusterReader(options.client, options.partitions)
    summary = LearnSummary(str(memory_dir))
    bar = tqdm(
        total=len(sources),
        desc="learning",
        unit="episode",
        disable=not options.progress or len(sources) < PROGRESS_THRESHOLD,
    )
    with bar:
        results, positions = reader.read(sources, options.reading(), summary.failed, options.on_error, bar.update)
    with Memory.lock(memory_dir, options.lock_timeout):
        storage.clean(Path(memory_dir))  # what a killed save may have left
        memory = Memory.open_or_create(memory_dir)
        changed = _settings_changed(memory, memory_dir, summary, options)
        chosen = _chosen(results, memory.known(), summary)
        if chosen:
            counts = reader.counts([positions[index] for index in chosen])
            memory.add_episodes([results[i].record for i in chosen], counts)
            changed = True
        summary.warnings += [check.message() for check in memory.constant_checks() if not check.ok]
        if changed:
            memory.save()
        summary.stats = memory.stats()
    return summary


def learn(
    paths: Iterable[str | Path],
    memory_dir: str | Path,
    *,
    mongodb: str | None = None,
    mongodb_collection: str = DESIGNATOR_COLLECTION,
    mongodb_timeout: float = MONGODB_TIMEOUT,
    neem_collection: str | None = None,
    **options: Any,
) -> LearnSummary:
    """Learn OWL files, NEEM files, episode folders or directories of them into ``memory_dir`` (created if needed).

    Designators are read from the files
    next to each OWL file, or with ``mongodb`` (a ``mongodb://`` URI; database
    ``roslog`` unless it names one) from that server's ``mongodb_collection``,
    giving up on an unreachable server after ``mongodb_timeout`` seconds; an
    episode without them is learned from its OWL alone (unless ``strict``).
    With ``neem_collection``, ``mongodb`` names a KnowRob 2 NEEM database
    instead, whose triples collection of that name is learned as one episode
    (besides ``paths``).  ``options`` are fields of :class:`LearnOptions`.
    """
    paths = list(paths)
    if neem_collection is not None:
        if mongodb is None:
            raise ValueError("a NEEM collection needs the MongoDB URI of its database (mongodb=...)")
        sources = find_episodes(paths) if paths else []
        sources.append(EpisodeSource(NeemCollection(mongodb, neem_collection, mongodb_timeout), None))
        return learn_sources(sources, memory_dir, **options)
    sources = find_episodes(paths)
    if mongodb is not None:
        where = MongoSource(mongodb, mongodb_collection, mongodb_timeout)
        sources = [EpisodeSource(source.owl, where) for source in sources]
    return learn_sources(sources, memory_dir, **options)
