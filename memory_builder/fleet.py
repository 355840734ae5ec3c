"""Reading episodes on a Dask cluster and merging their counts there.

A fleet's episodes are read, normalised and counted where they are, by the
cluster's workers: the episodes are cut into ``partitions`` contiguous
chunks, one task each.  A chunk's results stay on its worker; the client
gathers only what decides which episodes are learned -- each episode's record
(content hash, robot run, source, sizes), warnings and notices, or why it could not be
read -- and then asks for the counts of the chosen ones.  Those are summed on
the workers, pairwise in a tree (:class:`~memory_builder.training.EpisodeCounts`
addition is associative and commutative), and only the total travels to the
client, which updates the memory under its lock as for local learning
(:func:`memory_builder.learning.learn_sources`).  The memory is therefore the
same, byte for byte, whatever the number of workers or partitions.

The function that reads a chunk of episodes is the caller's, so that this
module knows nothing of the readers; it must be picklable (a module-level
function or a ``functools.partial`` of one).

    >>> from distributed import Client                                        # doctest: +SKIP
    >>> results, fetch = read_on_cluster(Client("tcp://10.0.0.5:8786"), sources, read_chunk)  # doctest: +SKIP
    >>> counts = fetch([0, 2, 3])   # the summed counts of episodes 0, 2 and 3  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Sequence
from typing import Any

from .training import EpisodeCounts

#: partitions per worker thread when the caller does not choose: enough to
#: balance episodes of different sizes, few enough to keep the scheduler idle
PARTITIONS_PER_THREAD = 4
#: seconds to reach a scheduler
CONNECT_TIMEOUT = 10


def chunks(items: Sequence, partitions: int) -> list[list]:
    """``items`` cut into at most ``partitions`` contiguous, nearly equal chunks.

    >>> chunks(list(range(7)), 3)
    [[0, 1, 2], [3, 4], [5, 6]]
    """
    if partitions < 1:
        raise ValueError(f"partitions must be at least 1, not {partitions}")
    size, extra = divmod(len(items), partitions)
    out, start = [], 0
    for i in range(min(partitions, len(items))):
        end = start + size + (i < extra)
        out.append(list(items[start:end]))
        start = end
    return out


def _without_counts(results: list) -> list:
    """Return what the client needs of a chunk's results: everything but the counts."""
    return [r if isinstance(r, Exception) else dataclasses.replace(r, counts=None) for r in results]


def _select(results: list, positions: list[int]) -> EpisodeCounts:
    total = EpisodeCounts()
    for i in positions:
        total.update(results[i].counts)
    return total


def _add(a: EpisodeCounts, b: EpisodeCounts) -> EpisodeCounts:
    return a + b


def tree_sum(client: Any, parts: list) -> EpisodeCounts:
    """Return the sum of the counts in ``parts`` (futures), added pairwise on the workers."""
    if not parts:
        return EpisodeCounts()
    while len(parts) > 1:
        pairs = [client.submit(_add, parts[i], parts[i + 1], pure=False) for i in range(0, len(parts) - 1, 2)]
        parts = pairs + ([parts[-1]] if len(parts) % 2 else [])
    return parts[0].result()


def connect(address: str, workers: int | None = None) -> Any:
    """Return a ``distributed.Client`` of the scheduler at ``address``, or of a new local cluster.

    With ``"local"`` the new cluster has ``workers`` single-threaded worker
    processes (default: one per core) listening on the loopback only.  Close it
    when done (it is a context manager); a local cluster closes with it.
    """
    try:
        from distributed import Client
    except ImportError as exc:
        raise ConnectionError(
            f"learning on a Dask cluster needs dask.distributed: pip install 'robot-memory[fleet]' ({exc})"
        ) from exc
    if address == "local":
        return Client(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",  # the HTTP endpoints, on the loopback too
        )
    try:
        return Client(address, timeout=CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise ConnectionError(f"no Dask scheduler at {address} ({exc})") from exc


def default_partitions(client: Any) -> int:
    """:data:`PARTITIONS_PER_THREAD` per worker thread of the cluster."""
    return PARTITIONS_PER_THREAD * max(1, sum(client.nthreads().values()))


def read_on_cluster(
    client: Any,
    sources: Sequence,
    read_chunk: Callable[[list], list],
    partitions: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> tuple[list, Callable[[list[int]], EpisodeCounts]]:
    """Read ``sources`` on ``client``'s cluster, a chunk at a time, with ``read_chunk``.

    ``read_chunk`` returns, per source, a result with ``counts`` or an
    exception for an unreadable episode.

    Returns the results in the order of ``sources``, their ``counts`` left on
    the workers (None), and ``fetch(indices)``, the summed counts of the
    results at ``indices``, added on the cluster.  ``progress(n)`` is called
    as each chunk of ``n`` episodes is read.
    """
    from distributed import as_completed

    if not sources:
        return [], lambda indices: EpisodeCounts()
    parts = chunks(list(sources), partitions or default_partitions(client))
    futures = [client.submit(read_chunk, part, pure=False) for part in parts]
    sizes = {future.key: len(part) for future, part in zip(futures, parts)}
    for future in as_completed(futures):
        future.result()  # a worker's crash surfaces here, not in a later step
        if progress is not None:
            progress(sizes[future.key])
    results = [r for part in client.gather([client.submit(_without_counts, f) for f in futures]) for r in part]
    where = [(k, i) for k, part in enumerate(parts) for i in range(len(part))]

    def fetch(indices: list[int]) -> EpisodeCounts:
        by_chunk: dict[int, list[int]] = {}
        for index in indices:
            chunk, position = where[index]
            by_chunk.setdefault(chunk, []).append(position)
        selected = [client.submit(_select, futures[k], positions, pure=False) for k, positions in by_chunk.items()]
        return tree_sum(client, selected)

    return results, fetch
