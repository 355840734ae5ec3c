"""Reading a batch of episodes: in this process, in worker processes, or on a Dask cluster.

:func:`read_episodes` reads episodes in the order given, by worker processes
(one per core, forked: rdflib's RDF/XML parser is most of the time) when
there are many; no input ends a batch, an unreadable episode gives its
:class:`~memory_builder.errors.LogError`.  :class:`EpisodeReader` is the
interface :func:`memory_builder.learning.learn_sources` reads through, with
two implementations: :class:`LocalReader` (this machine; a new episode's
counts are added to one total as soon as it is read, :mod:`running_counts`)
and :class:`ClusterReader` (a Dask cluster's workers, :mod:`fleet`).  The
memory is the same either way.
"""

from __future__ import annotations

import functools
import multiprocessing
import warnings
from collections.abc import Callable, Generator, Iterable
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Protocol

from . import fleet
from .episodes import DocumentCache, EpisodeSource, read_episode
from .errors import LogError
from .machine import usable_cores
from .memory import EpisodeRecord
from .running_counts import EpisodeResult, RunningCounts
from .training import EpisodeCounts

PARALLEL_THRESHOLD = 8  # episodes; fewer are read in this process
#: A skipped episode: its source and the problem (what a summary lists).
Failure = tuple[str, str]


class EpisodeSkipped(UserWarning):
    """An episode could not be read and was left out (``on_error="skip"``)."""


def _read_or_error(source: EpisodeSource, options: dict, cache: DocumentCache) -> EpisodeResult | LogError:
    """Return the episode's result, or why it cannot be learned: no input ends a batch.

    The error is a new one, without the exception chain that caused it, so that
    it pickles to another process whatever the chain holds (pickling support
    such as the one distributed installs sends the chain along).
    """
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
    """Read a chunk of episodes, their documents once: a Dask worker's task (:mod:`fleet`)."""
    cache = DocumentCache()
    return [_read_or_error(source, options, cache) for source in sources]


def read_episodes(
    sources: list[EpisodeSource], options: dict, jobs: int | None = None
) -> Generator[EpisodeResult | LogError, None, None]:
    """Return each source's result (or its :class:`LogError`), in the order given.

    The sources are read by ``jobs`` worker processes (default: one per core)
    when there are at least ``PARALLEL_THRESHOLD`` episodes.
    """
    jobs = usable_cores() if jobs is None else jobs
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
    """Read the episodes at source positions ``wanted`` again, counts included.

    :class:`RunningCounts` needs them when another learner saved episodes
    meanwhile; :class:`LogError` for one that no longer reads as it did.
    """
    first = {position: result for position, result in zip(positions, results)}
    again = []
    for position, result in zip(wanted, read_episodes([sources[p] for p in wanted], options)):
        if isinstance(result, LogError) or result.record.hash != first[position].record.hash:
            raise LogError(str(sources[position].owl), "episode", "changed while it was being learned; learn it again")
        again.append(result)
    return again


def _read_all(
    sources: list[EpisodeSource],
    read: Iterable[EpisodeResult | LogError],
    failed: list[Failure],
    on_error: str,
    add: Callable[[int, EpisodeResult], EpisodeResult],
    tick: Callable[[], None],
) -> tuple[list[EpisodeResult], list[int]]:
    """Return every readable episode's result (passed through ``add``) and its position among the sources.

    An unreadable one is skipped with a warning or, with ``on_error="abort"``, raised.
    """
    results: list[EpisodeResult] = []
    positions: list[int] = []
    for position, (source, result) in enumerate(zip(sources, read)):
        tick()
        if isinstance(result, LogError):
            if on_error == "abort":
                if isinstance(read, Generator):
                    read.close()
                raise result
            failed.append((str(source.owl), str(result)))
            warnings.warn(f"skipped episode: {result}", EpisodeSkipped, stacklevel=3)
        else:
            results.append(add(position, result))
            positions.append(position)
    return results, positions


class EpisodeReader(Protocol):
    """Reads a batch's episodes and then sums the counts of those the memory chose."""

    def read(
        self, sources: list[EpisodeSource], reading: dict, failed: list[Failure], on_error: str, tick: Callable
    ) -> tuple[list[EpisodeResult], list[int]]:
        """Return every readable episode's result (without its counts once summed) and its source position.

        An unreadable one is entered in ``failed`` (or raised, with ``on_error="abort"``).
        """
        ...

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        """Return the summed counts of the episodes at source positions ``wanted``."""
        ...


class LocalReader:
    """Worker processes of this machine (or this process).

    The counts of new episodes are summed as they are read (:mod:`running_counts`).
    """

    def __init__(self, learned: Iterable[EpisodeRecord], jobs: int | None) -> None:
        self.running, self.jobs = RunningCounts(learned), jobs
        self._again: Callable[[list[int]], list[EpisodeResult]] = lambda positions: []

    def read(
        self, sources: list[EpisodeSource], reading: dict, failed: list[Failure], on_error: str, tick: Callable
    ) -> tuple[list[EpisodeResult], list[int]]:
        """Read the episodes on this machine, summing the counts of new ones as they are read."""
        found = read_episodes(sources, reading, self.jobs)
        results, positions = _read_all(sources, found, failed, on_error, self.running.add, tick)
        self._again = functools.partial(_read_again, sources, results, positions, reading)
        return results, positions

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        """Return the summed counts of the episodes at source positions ``wanted``, reading some again if need be."""
        return self.running.fetch(wanted, self._again)


class ClusterReader:
    """A Dask cluster's workers (:mod:`fleet`).

    The counts stay on the workers until the chosen ones are summed there.
    """

    def __init__(self, client: Any, partitions: int | None) -> None:
        self.client, self.partitions = client, partitions
        self._fetch: Callable[[list[int]], EpisodeCounts] = lambda wanted: EpisodeCounts()

    def read(
        self, sources: list[EpisodeSource], reading: dict, failed: list[Failure], on_error: str, tick: Callable
    ) -> tuple[list[EpisodeResult], list[int]]:
        """Read the episodes on the cluster, a chunk per task, their counts left on the workers."""
        chunk = functools.partial(_read_chunk, options=reading)
        found, self._fetch = fleet.read_on_cluster(self.client, sources, chunk, self.partitions, tick)
        return _read_all(sources, found, failed, on_error, lambda _, result: result, lambda: None)

    def counts(self, wanted: list[int]) -> EpisodeCounts:
        """Return the summed counts of the episodes at source positions ``wanted``, added on the cluster."""
        return self._fetch(wanted)
