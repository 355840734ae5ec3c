"""One episode: where its files are, and reading it into formula counts (log format §1-§8).

An episode is an OWL file of the semrec logger with its designator documents
(a ``.bson`` or ``.json`` dump next to it, or a live MongoDB), or a NEEM
(:mod:`neem_sources`).  :func:`find_episodes` finds them under paths;
:func:`read_episode` reads one: parse, task tree, drop the thesis's
bookkeeping contexts, join designators, normalise values, count formula keys
(:func:`memory_builder.training.count_formulas`).  A designator link without
a document (or with conflicting ones) costs only itself: the episode is
counted with everything else and the unresolved links are noted
(``strict=True`` refuses the episode instead).  :class:`DocumentCache` keeps
the documents of the last files read, which the episodes of one experiment
share.  Reading many episodes at once is :mod:`episode_readers`'.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .designator_reader import (
    MongoSource,
    Pairs,
    collapsed_lists,
    designator_id,
    index_documents,
    read_bson,
    read_json_lines,
    read_mongodb,
)
from .errors import LogError
from .format_check import check_cram_log, is_cram_cloud_logger
from .memory import EpisodeRecord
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
from .owl_reader import OwlLog, read_owl
from .run_identity import run_identity
from .running_counts import EpisodeResult
from .task_tree import NO_DOCUMENT, Task, Unresolved, attach_designators, build_tree, iter_tasks
from .training import MAX_DESIGNATOR_PROPERTIES, count_formulas, drop_oversized
from .xml_guard import time_limit

DESIGNATOR_FILES = ("logged_designators.bson", "logged_designators.json")
EPISODE_SUFFIXES = (".owl", ".jsonld", ".ttl")
EPISODE_KINDS = (*EPISODE_SUFFIXES, TRIPLES_DUMP)
CACHED_FILES = 8  # designator files whose documents DocumentCache keeps


@dataclass(frozen=True)
class EpisodeSource:
    """An OWL file and where its designators are.

    They are in a ``.bson``/``.json`` file or a live MongoDB (:class:`MongoSource`,
    or its ``mongodb://`` URI); the place is None when the episode links no
    designators.  A NEEM (a file, or a live
    :class:`~memory_builder.neem_sources.NeemCollection`) has none.
    """

    owl: Path | NeemCollection
    designators: Path | MongoSource | str | None


def _next_to(owl: Path) -> Path | None:
    return next((owl.parent / n for n in DESIGNATOR_FILES if (owl.parent / n).is_file()), None)


def _episode_files(folder: Path) -> list[Path]:
    """Return the episode files under a folder: OWL files and NEEMs (:mod:`neem_sources`)."""
    found = [p for p in folder.rglob("*") if p.suffix.lower() in EPISODE_SUFFIXES or p.name == TRIPLES_DUMP]
    return sorted(p for p in found if p.is_file() or p.is_symlink())


def find_episodes(paths: Iterable[str | Path]) -> list[EpisodeSource]:
    """Return the sources of OWL files, NEEM files, episode folders or directories of episode folders.

    The designators are found next to each OWL file (a NEEM has none).
    """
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
    """Designator documents per source, read once while its episodes are read.

    Collections are shared by the episodes of an experiment (log format §2.7),
    which sit side by side; the last ``CACHED_FILES`` files are kept, not
    every file of the call.  A MongoDB server that failed once fails the later
    episodes at once, with the same error, instead of each waiting for it
    again.
    """

    def __init__(self) -> None:
        self._files: OrderedDict[Path, tuple[dict[str, list[Pairs]], list[str]]] = OrderedDict()
        self._failed: dict[MongoSource, LogError] = {}

    def index(self, source: Path | MongoSource | str, ids: set[str]) -> tuple[dict[str, list[Pairs]], list[str]]:
        """Return the documents of ``source`` by designator ID, and the warnings about them.

        A file is read once while it is cached; a MongoDB server is asked for the
        documents of ``ids``, and one that failed raises its error again at once.
        """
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
    """Return the documents as text for the episode's hash.

    That is their ``repr`` (what memories have always hashed), or for documents
    too deeply nested for it an equivalent walk with an explicit stack.
    """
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
    """Return one episode's formula counts; :class:`LogError` if it cannot be learned.

    With ``strict``, also if a designator link cannot be resolved.
    """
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
    """Return whether an RDF/XML file is a NEEM: SOMA individuals, or a cram_cloud_logger episode."""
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
    """Return a NEEM's counts; its actions not learned, by type and reason, go with them."""
    record = EpisodeRecord(
        hash=episode.hash, source=episode.source, tasks=0, designators=0, databases=0, warnings=0, run=episode.run
    )
    result = _counted(episode.roots, record, episode.warnings, [], strict)
    result.dropped = sorted((kind, reason, n) for (kind, reason), n in episode.dropped.items())
    return result


def _counted(
    roots: list[Task], record: EpisodeRecord, warnings_: list[str], notices: list[str], strict: bool
) -> EpisodeResult:
    """Normalise a joined task tree, drop oversized designators and count its formulas.

    These are the steps every kind of episode shares.
    """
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
