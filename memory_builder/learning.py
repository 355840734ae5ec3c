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
import functools
import multiprocessing
import os
import warnings
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from tqdm import tqdm

from . import fleet, storage
from .designator_reader import (
    DESIGNATOR_COLLECTION,
    MONGODB_TIMEOUT,
    MongoSource,
    Pairs,
    collapsed_lists,
    designator_id,
    index_documents,
    read_bson,
    read_json_lines,
    read_mongodb,
)
from .errors import LogError, MemoryFormatError
from .format_check import check_cram_log, is_cram_cloud_logger
from .memory import CALIBRATED, MEMORY_FILE, EpisodeRecord, Memory
from .neem_reader import DUL, NeemEpisode, read_neem
from .neem_sources import (
    TRIPLES_DUMP,
    NeemCollection,
    base_of,
    from_graph,
    is_neem_file,
    read_neem_file,
    read_triples_collection,
)
from .normalise import DEFAULT_DROPPED_CONTEXTS, dropped_contexts, filter_tasks, normalise_values
from .novelty import Known
from .owl_reader import OwlLog, read_owl
from .run_identity import run_identity
from .running_counts import EpisodeResult, RunningCounts
from .task_tree import NO_DOCUMENT, Task, Unresolved, attach_designators, build_tree, iter_tasks
from .training import MAX_DESIGNATOR_PROPERTIES, EpisodeCounts, count_formulas, drop_oversized
from .weights import check_constant
from .xml_guard import time_limit

DESIGNATOR_FILES = ("logged_designators.bson", "logged_designators.json")
EPISODE_SUFFIXES = (".owl", ".jsonld", ".ttl")
EPISODE_KINDS = (*EPISODE_SUFFIXES, TRIPLES_DUMP)
PROGRESS_THRESHOLD = 10
PARALLEL_THRESHOLD = 8  # episodes; fewer are read in this process
CACHED_FILES = 8  # designator files whose documents DocumentCache keeps


class EpisodeSkipped(UserWarning):
    """An episode could not be read and was left out (``on_error="skip"``)."""


class UnresolvedDesignators(UserWarning):
    """An episode was learned without some of its designators (no document, or
    conflicting ones); one warning per episode."""


@dataclass(frozen=True)
class EpisodeSource:
    """An OWL file and where its designators are: a ``.bson``/``.json`` file,
    a live MongoDB (:class:`MongoSource`, or its ``mongodb://`` URI), or None
    when the episode links no designators.  A NEEM (a file, or a live
    :class:`~memory_builder.neem_sources.NeemCollection`) has none."""

    owl: Path | NeemCollection
    designators: Path | MongoSource | str | None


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
        """The one-line summary of the CLI."""
        s = self.stats
        return (
            f"learned {len(self.learned)} episode(s) ({self.tasks} tasks, {self.databases} training "
            f"databases, {self.unresolved_designators} unresolved designator links), "
            f"{len(self.already_known)} already known, {len(self.failed)} skipped; "
            f"memory {self.memory_dir}: {s.get('episodes', 0)} episodes, {s.get('formulas', 0)} formulas, "
            f"c = {s.get('constant', 0):g}"
        )

    def to_json(self) -> dict:
        """The summary as one JSON object (``robot-memory learn --json``)."""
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


def _next_to(owl: Path) -> Path | None:
    return next((owl.parent / n for n in DESIGNATOR_FILES if (owl.parent / n).is_file()), None)


def _episode_files(folder: Path) -> list[Path]:
    """The episode files under a folder: OWL files and NEEMs (:mod:`neem_sources`)."""
    found = [p for p in folder.rglob("*") if p.suffix.lower() in EPISODE_SUFFIXES or p.name == TRIPLES_DUMP]
    return sorted(p for p in found if p.is_file() or p.is_symlink())


def find_episodes(paths: Iterable[str | Path]) -> list[EpisodeSource]:
    """OWL files, NEEM files, episode folders or directories of episode folders
    -> sources, designators found next to each OWL file (a NEEM has none)."""
    owls: list[Path] = []
    for path in map(Path, paths):
        if path.is_dir():
            found = _episode_files(path)
            if not found:
                raise LogError(path, "directory", f"contains no episode ({', '.join(EPISODE_KINDS)})")
            owls += found
        elif path.exists() or path.is_symlink():  # anything but a regular file is refused when it is read
            owls.append(path)
        else:
            raise LogError(path, "path", "does not exist")
    return [EpisodeSource(owl, None if is_neem_file(owl) else _next_to(owl)) for owl in dict.fromkeys(owls)]


class DocumentCache:
    """Designator documents per source, read once while its episodes are read
    (collections are shared by the episodes of an experiment, log format §2.7,
    which sit side by side); the last ``CACHED_FILES`` files are kept, not
    every file of the call.  A MongoDB server that failed once fails the later
    episodes at once, with the same error, instead of each waiting for it
    again."""

    def __init__(self) -> None:
        self._files: OrderedDict[Path, tuple[dict[str, list[Pairs]], list[str]]] = OrderedDict()
        self._failed: dict[MongoSource, LogError] = {}

    def index(self, source: Path | MongoSource | str, ids: set[str]) -> tuple[dict[str, list[Pairs]], list[str]]:
        if isinstance(source, str) and source.startswith(("mongodb://", "mongodb+srv://")):
            source = MongoSource(source)
        if isinstance(source, MongoSource):
            if source in self._failed:
                raise self._failed[source]
            try:
                docs = read_mongodb(source, ids)
            except LogError as exc:
                self._failed[source] = exc
                raise
            return index_documents(docs), _collapsed_warnings(str(source), docs)
        path = Path(source)
        if path not in self._files:
            if not path.is_file():
                raise LogError(path, "designator documents", "file does not exist")
            problems: list[str] = []
            if path.suffix == ".bson":
                docs = read_bson(path)
            else:
                docs, problems = read_json_lines(path)
            self._files[path] = index_documents(docs), problems + _collapsed_warnings(str(path), docs)
            if len(self._files) > CACHED_FILES:
                self._files.popitem(last=False)
        self._files.move_to_end(path)
        return self._files[path]


def _collapsed_warnings(where: str, docs: list[Pairs]) -> list[str]:
    """One warning per document whose empty-key lists look collapsed."""
    out = []
    for doc in docs:
        paths = collapsed_lists(doc)
        if paths:
            ident = designator_id(doc) or "without an ID"
            out.append(
                f"{where}: designator {ident}: {', '.join(paths)} look like collapsed lists (log format §2.4): "
                "repeated empty keys were lost, as when a dump is decoded into dicts and stored again; "
                "load it with mongorestore (which keeps them) and learn again"
            )
    return out


def _text(documents: list) -> str:
    """The documents as text for the episode's hash: their ``repr`` (what
    memories have always hashed), or for documents too deeply nested for it
    an equivalent walk with an explicit stack."""
    try:
        return repr(documents)
    except RecursionError:
        parts: list[str] = []
        stack: list[object] = [documents]
        while stack:
            item = stack.pop()
            if isinstance(item, (Pairs, list)):
                pairs = item.pairs if isinstance(item, Pairs) else list(enumerate(item))
                parts.append(f"<{type(item).__name__}:{len(pairs)}")
                stack.extend(value for _, value in reversed(pairs))
                stack.extend(_Key(key) for key, _ in reversed(pairs))
            else:
                parts.append(repr(item))
        return "".join(parts)


class _Key(str):
    """A key in :func:`_text`'s walk."""


def _hash(log: OwlLog, index: dict[str, list[Pairs]], ids: set[str]) -> str:
    digest = log.digest.copy()  # the OWL file's bytes as they were read
    for ident in sorted(ids):
        digest.update(b"\0" + ident.encode() + b"\0" + _text([d["designator"] for d in index.get(ident, [])]).encode())
    return digest.hexdigest()


def _unresolved_notices(owl: Path, source: EpisodeSource, unresolved: list[Unresolved], links: int) -> list[str]:
    """One notice for the episode, plus one per designator with conflicting documents."""
    if source.designators is None:
        return [
            f"{owl}: no designator documents ({' or '.join(DESIGNATOR_FILES)} next to it): "
            f"its {links} designator links are unresolved; learned from the OWL file alone"
        ]
    missing = sum(u.problem == NO_DOCUMENT for u in unresolved)
    conflicting = sorted({u.ident: u.problem for u in unresolved if u.problem != NO_DOCUMENT}.items())
    notices = [
        f"{owl}: {len(unresolved)} of {links} designator links unresolved ({missing} without a "
        f"document in {source.designators}, {len(unresolved) - missing} with conflicting ones); "
        "learned without them"
    ]
    notices += [f"{owl}: designator {ident}: {problem}; left unresolved" for ident, problem in conflicting]
    return notices


def read_episode(
    source: EpisodeSource,
    *,
    keep_goal_perform: bool = False,
    contexts: tuple[str, ...] = DEFAULT_DROPPED_CONTEXTS,
    cache: DocumentCache | None = None,
    strict: bool = False,
) -> EpisodeResult:
    """One episode's formula counts; :class:`LogError` if it cannot be learned
    (with ``strict``, also if a designator link cannot be resolved)."""
    where = str(source.owl)
    try:
        with time_limit(where):
            if isinstance(source.owl, NeemCollection):
                neem = read_triples_collection(source.owl)
                return _neem_result(read_neem(neem, dropped_contexts(keep_goal_perform, contexts)), strict)
            return _read_episode(Path(source.owl), source, keep_goal_perform, contexts, cache, strict)
    except OSError as exc:
        raise LogError(where, "file", f"cannot read ({exc})") from exc
    except RecursionError as exc:
        raise LogError(
            where, "episode", "nested too deeply to read (a designator or task tree thousands of levels deep?)"
        ) from exc


def looks_like_neem(log: OwlLog) -> bool:
    """An RDF/XML file that is a NEEM: SOMA individuals, or a cram_cloud_logger episode."""
    return any(ns.startswith(DUL) for ns in log.namespaces) or is_cram_cloud_logger(log)


def _read_episode(
    owl: Path,
    source: EpisodeSource,
    keep_goal_perform: bool,
    contexts: tuple[str, ...],
    cache: DocumentCache | None,
    strict: bool,
) -> EpisodeResult:
    """:func:`read_episode` of a file, without the budget and error translation."""
    dropped = dropped_contexts(keep_goal_perform, contexts)
    if is_neem_file(owl):
        return _neem_result(read_neem(read_neem_file(owl), dropped), strict)
    log = read_owl(owl)
    if looks_like_neem(log):
        neem = from_graph(str(owl), log.graph, base_of(owl))
        del log
        return _neem_result(read_neem(neem, dropped), strict)
    check_cram_log(log)
    log.graph = None
    roots = filter_tasks(build_tree(log), dropped, log.warnings)
    if not roots:
        raise LogError(
            owl,
            "task tree",
            f"none of its {len(log.tasks)} tasks is left after dropping the "
            f"contexts {', '.join(sorted(dropped))} (log format §5.7): nothing to learn",
        )
    links = [ident for task in iter_tasks(roots) for _, ident in task.designator_links]
    ids = set(links)
    index: dict[str, list[Pairs]] = {}
    if ids and source.designators is not None:
        index, problems = (cache or DocumentCache()).index(source.designators, ids)
        log.warnings += problems
    unresolved = attach_designators(roots, index, str(owl), log.warnings)
    if unresolved and strict:
        first = unresolved[0]
        problem = (
            f"no designator documents: none of {', '.join(DESIGNATOR_FILES)} is next to it"
            if source.designators is None
            else first.problem
        )
        raise LogError(
            owl,
            f"designator {first.ident} of task {first.task}",
            f"{problem} ({len(unresolved)} unresolved link(s); strict mode)",
        )
    notices = _unresolved_notices(owl, source, unresolved, len(links)) if unresolved else []
    record = EpisodeRecord(
        hash=_hash(log, index, ids),
        source=str(owl),
        tasks=0,
        designators=0,
        databases=0,
        warnings=0,
        unresolved=len(unresolved),
        run=run_identity(log.tasks.values()),
    )
    return _counted(roots, record, log.warnings, notices, strict)


def _neem_result(episode: NeemEpisode, strict: bool) -> EpisodeResult:
    """A NEEM's counts; its actions not learned, by type and reason, go with them."""
    record = EpisodeRecord(
        hash=episode.hash, source=episode.source, tasks=0, designators=0, databases=0, warnings=0, run=episode.run
    )
    result = _counted(episode.roots, record, episode.warnings, [], strict)
    result.dropped = sorted((kind, reason, n) for (kind, reason), n in episode.dropped.items())
    return result


def _counted(
    roots: list[Task], record: EpisodeRecord, warnings_: list[str], notices: list[str], strict: bool
) -> EpisodeResult:
    """Normalise a joined task tree, drop oversized designators and count its
    formulas (the steps every kind of episode shares)."""
    where = record.source
    normalise_values(roots)
    oversized = drop_oversized(roots)  # before any pair is made
    if oversized and strict:
        task, key, size = oversized[0]
        raise LogError(
            where,
            f"designator {key} of task {task}",
            f"{size} properties, more than the limit of {MAX_DESIGNATOR_PROPERTIES} (strict mode)",
        )
    notices = notices + [
        f"{where}: designator {key} of task {task}: {size} properties, more than the limit of "
        f"{MAX_DESIGNATOR_PROPERTIES} (its property pairs grow quadratically); left out"
        for task, key, size in oversized
    ]
    counts = count_formulas(roots)
    tasks = list(iter_tasks(roots))
    record = dataclasses.replace(
        record,
        tasks=len(tasks),
        designators=sum(len(t.parameters) for t in tasks),
        databases=sum(counts.task.values()),
        warnings=len(warnings_) + len(notices),
    )
    return EpisodeResult(record, counts, warnings_, notices)


def _read_or_error(source: EpisodeSource, options: dict, cache: DocumentCache) -> EpisodeResult | LogError:
    """The episode's result, or why it cannot be learned: no input ends a batch.
    The error is a new one, without the exception chain that caused it, so that
    it pickles to another process whatever the chain holds (pickling support
    such as the one distributed installs sends the chain along)."""
    try:
        return read_episode(source, cache=cache, **options)
    except LogError as exc:
        return LogError(exc.path, exc.element, exc.problem)
    except Exception as exc:  # a reader bug must cost one episode, not the batch
        return LogError(str(source.owl), "episode", f"cannot be read: {type(exc).__name__}: {exc}")


_WORKER_CACHE: DocumentCache | None = None


def _read_in_worker(source: EpisodeSource, options: dict) -> EpisodeResult | LogError:
    global _WORKER_CACHE
    if _WORKER_CACHE is None:
        _WORKER_CACHE = DocumentCache()
    return _read_or_error(source, options, _WORKER_CACHE)


def _read_chunk(sources: list[EpisodeSource], options: dict) -> list[EpisodeResult | LogError]:
    """A Dask worker's task: a chunk of episodes, their documents read once (:mod:`fleet`)."""
    cache = DocumentCache()
    return [_read_or_error(source, options, cache) for source in sources]


def default_jobs() -> int:
    """The cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def read_episodes(
    sources: list[EpisodeSource], options: dict, jobs: int | None = None
) -> Generator[EpisodeResult | LogError, None, None]:
    """Each source's result (or its :class:`LogError`), in the order given;
    read by ``jobs`` worker processes (default: one per core) when there are
    at least ``PARALLEL_THRESHOLD`` episodes."""
    jobs = default_jobs() if jobs is None else jobs
    if jobs <= 1 or len(sources) < PARALLEL_THRESHOLD or "fork" not in multiprocessing.get_all_start_methods():
        cache = DocumentCache()
        for source in sources:
            yield _read_or_error(source, options, cache)
        return
    # fork: the workers start at once (spawning would re-import rdflib and pracmln in each)
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        chunk = max(1, len(sources) // (jobs * 4))
        yield from pool.map(_read_in_worker, sources, [options] * len(sources), chunksize=chunk)


def _read_again(
    sources: list[EpisodeSource],
    results: list[EpisodeResult],
    positions: list[int],
    options: dict,
    wanted: list[int],
) -> list[EpisodeResult]:
    """The episodes at source positions ``wanted`` read again, counts included
    (:class:`RunningCounts`: another learner saved episodes meanwhile);
    :class:`LogError` for one that no longer reads as it did."""
    first = {position: result for position, result in zip(positions, results)}
    again = []
    for position, result in zip(wanted, read_episodes([sources[p] for p in wanted], options)):
        if isinstance(result, LogError) or result.record.hash != first[position].record.hash:
            raise LogError(str(sources[position].owl), "episode", "changed while it was being learned; learn it again")
        again.append(result)
    return again


def _opened(memory_dir: str | Path, weights: str | None, prior_variance: float | None, lock_timeout: float) -> Memory:
    """The memory as it is, checked to take the weight mode before any episode
    is read (ValueError; a damaged memory: MemoryFormatError)."""
    try:
        memory = Memory.open_or_create(memory_dir)
    except MemoryFormatError:
        with Memory.lock(memory_dir, lock_timeout):  # or another learner was saving it: look again after it
            memory = Memory.open_or_create(memory_dir)
    if weights is not None:
        memory.set_weights(weights, prior_variance)  # raises, changing nothing on disk, if it cannot
    return memory


def _read_all(
    sources: list[EpisodeSource],
    read: Iterable[EpisodeResult | LogError],
    summary: LearnSummary,
    on_error: str,
    add: Callable[[int, EpisodeResult], EpisodeResult],
    tick: Callable[[], None],
) -> tuple[list[EpisodeResult], list[int]]:
    """Every readable episode's result (passed through ``add``) and its position
    among the sources; an unreadable one is skipped with a warning or, with
    ``on_error="abort"``, raised."""
    results: list[EpisodeResult] = []
    positions: list[int] = []
    for position, (source, result) in enumerate(zip(sources, read)):
        tick()
        if isinstance(result, LogError):
            if on_error == "abort":
                if isinstance(read, Generator):
                    read.close()
                raise result
            summary.failed.append((str(source.owl), str(result)))
            warnings.warn(f"skipped episode: {result}", EpisodeSkipped, stacklevel=3)
        else:
            results.append(add(position, result))
            positions.append(position)
    return results, positions


def _settings_changed(memory: Memory, memory_dir: str | Path, summary: LearnSummary, options: LearnOptions) -> bool:
    """Bring the locked memory's settings to this call's; whether that changed it
    (a damaged derived file is regenerated; another task filter is refused)."""
    changed = not memory.memory_path.exists()
    damaged = memory.damaged()
    if damaged:
        summary.notices.append(
            f"{memory_dir}: {', '.join(damaged)} did not match {MEMORY_FILE} (damaged or edited); regenerated from it"
        )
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
    """The indices of the results that are new (:mod:`novelty`), each entered in
    ``summary``; the others are noted as already known."""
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
    episode; another writer's lock is waited for ``lock_timeout`` seconds."""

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
        if self.on_error not in ("skip", "abort"):
            raise ValueError(f"on_error must be 'skip' or 'abort', not {self.on_error!r}")
        if self.constant is not None:
            object.__setattr__(self, "constant", check_constant(self.constant))
        if self.weights is None and self.prior_variance is not None:
            object.__setattr__(self, "weights", CALIBRATED)

    def reading(self) -> dict:
        """The options of :func:`read_episode`."""
        return {"keep_goal_perform": self.keep_goal_perform, "contexts": self.contexts, "strict": self.strict}

    def dropped(self) -> tuple[str, ...]:
        return tuple(sorted(dropped_contexts(self.keep_goal_perform, self.contexts)))


def learn_sources(
    sources: list[EpisodeSource], memory_dir: str | Path, options: LearnOptions | None = None, **changes: Any
) -> LearnSummary:
    """Learn explicit sources (designators given per episode, or a MongoDB
    collection) with ``options`` (:class:`LearnOptions`; ``changes`` are
    fields of it, e.g. ``strict=True``)."""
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
        results, positions = reader.read(sources, options.reading(), summary, options.on_error, bar.update)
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


class EpisodeReader(Protocol):
    """Reads a batch's episodes and then sums the counts of those the memory chose."""

    def read(
        self, sources: list[EpisodeSource], reading: dict, summary: LearnSummary, on_error: str, tick: Callable
    ) -> tuple[list[EpisodeResult], list[int]]:
        """Every readable episode's result (without its counts once summed) and its source position."""
        ...

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        """The summed counts of the episodes at source positions ``wanted``."""
        ...


class LocalReader:
    """Worker processes of this machine (or this process); the counts of new
    episodes are summed as they are read (:mod:`running_counts`)."""

    def __init__(self, learned: Iterable[EpisodeRecord], jobs: int | None) -> None:
        self.running, self.jobs = RunningCounts(learned), jobs
        self._again: Callable[[list[int]], list[EpisodeResult]] = lambda positions: []

    def read(self, sources, reading, summary, on_error, tick):
        found = read_episodes(sources, reading, self.jobs)
        results, positions = _read_all(sources, found, summary, on_error, self.running.add, tick)
        self._again = functools.partial(_read_again, sources, results, positions, reading)
        return results, positions

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        return self.running.fetch(wanted, self._again)


class ClusterReader:
    """A Dask cluster's workers (:mod:`fleet`): the counts stay on the workers
    until the chosen ones are summed there."""

    def __init__(self, client: Any, partitions: int | None) -> None:
        self.client, self.partitions = client, partitions
        self._fetch: Callable[[list[int]], EpisodeCounts] = lambda wanted: EpisodeCounts()

    def read(self, sources, reading, summary, on_error, tick):
        chunk = functools.partial(_read_chunk, options=reading)
        found, self._fetch = fleet.read_on_cluster(self.client, sources, chunk, self.partitions, tick)
        return _read_all(sources, found, summary, on_error, lambda _, result: result, lambda: None)

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        return self._fetch(wanted)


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
    """Learn OWL files, NEEM files, episode folders or directories of them into
    ``memory_dir`` (created if needed).  Designators are read from the files
    next to each OWL file, or with ``mongodb`` (a ``mongodb://`` URI; database
    ``roslog`` unless it names one) from that server's ``mongodb_collection``,
    giving up on an unreachable server after ``mongodb_timeout`` seconds; an
    episode without them is learned from its OWL alone (unless ``strict``).
    With ``neem_collection``, ``mongodb`` names a KnowRob 2 NEEM database
    instead, whose triples collection of that name is learned as one episode
    (besides ``paths``).  ``options`` are fields of :class:`LearnOptions`."""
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
