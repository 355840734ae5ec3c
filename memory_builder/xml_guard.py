"""Bounded, hardened reading of OWL files (docs/hardening.md).

semrec files declare one XML entity per namespace prefix in their internal
DTD (``<!ENTITY log "http://...#">``, log format §1.1) and use them in every IRI,
so entities cannot simply be forbidden.  Before rdflib sees a file:

* it must be a regular file of at most :data:`MAX_OWL_BYTES` bytes, counted
  as they are read (:func:`memory_builder.files.read_regular`: a FIFO or
  ``/dev/zero`` is refused, not waited for);
* every entity must be an internal general entity whose value refers to no
  other entity (nested expansion, the "billion laughs" file, is refused);
  parameter and external (``SYSTEM``/``PUBLIC``) entities are refused;
* all references together may expand to at most :data:`MAX_EXPANSION`
  characters (the "quadratic blowup" file: one long entity used very often).

rdflib then parses with defusedxml's hardened expat reader, which refuses
external entities and DTDs on its own as well.  :func:`time_limit` bounds the
wall-clock time of reading one episode.

    >>> check_entities(b'<!DOCTYPE r [<!ENTITY a "&b;">]><r/>', "x.owl")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    memory_builder.errors.LogError: x.owl: entity a: refers to other entities; nested entity expansion ...
"""

from __future__ import annotations

import os
import re
import signal
import stat
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import LogError

MAX_OWL_BYTES = 256 * 2**20
MAX_EXPANSION = 64 * 2**20
MAX_ENTITIES = 1024
#: seconds one episode may take to read (parse, tree, join), plus SECONDS_PER_MB for
#: each megabyte of its OWL file (a long day's log is large); None: no limit
EPISODE_SECONDS: float | None = 120.0
SECONDS_PER_MB = 2.0

_SUBSET = re.compile(rb"<!DOCTYPE\s[^\[>]*\[(.*?)\]\s*>", re.S)
_DECLARATION = re.compile(rb"<!ENTITY\b")
_ENTITY = re.compile(rb"""<!ENTITY\s+(%\s+)?([A-Za-z_][\w.:-]*)\s+(?:"([^"]*)"|'([^']*)'|(SYSTEM|PUBLIC)\b[^>]*)\s*>""")


def check_entities(data: bytes, path: str | Path) -> None:
    """Refuse entity declarations that could expand without bound (module docstring)."""
    start = data.find(b"<!DOCTYPE")
    if start < 0:
        return
    match = _SUBSET.match(data, start)
    if match is None:
        if _DECLARATION.search(data, start):
            raise LogError(path, "DTD", "the internal DTD subset is not closed; refused")
        return
    subset = match.group(1)
    found = list(_ENTITY.finditer(subset))
    if len(found) != len(_DECLARATION.findall(subset)):
        raise LogError(path, "DTD", "an entity declaration that is not a plain quoted value; refused")
    if len(found) > MAX_ENTITIES:
        raise LogError(path, "DTD", f"{len(found)} entity declarations, more than {MAX_ENTITIES}; refused")
    body = data[match.end() :]
    expansion = 0
    for entity in found:
        name = entity.group(2).decode("utf-8", "replace")
        if entity.group(1):
            raise LogError(path, f"entity {name}", "a parameter entity; refused")
        if entity.group(5):
            raise LogError(path, f"entity {name}", "an external entity; refused (nothing outside the file is read)")
        value = entity.group(3) if entity.group(3) is not None else entity.group(4)
        if b"&" in value or b"%" in value:
            raise LogError(
                path,
                f"entity {name}",
                "refers to other entities; nested entity expansion is refused (a 'billion laughs' file?)",
            )
        expansion += body.count(b"&" + entity.group(2) + b";") * len(value)
    if expansion > MAX_EXPANSION:
        raise LogError(
            path,
            "entities",
            f"references would expand to {expansion:,} characters, more than the "
            f"limit of {MAX_EXPANSION:,} (a 'quadratic blowup' file?)",
        )


class _Timeout(BaseException):
    """Not an Exception: no ``except Exception`` on the way may swallow it."""


def episode_budget(path: str | Path) -> float | None:
    """Return the seconds reading the episode of OWL file ``path`` may take.

    That is :data:`EPISODE_SECONDS` plus :data:`SECONDS_PER_MB` per megabyte of a
    regular file (anything else gets the base and is refused when read).
    """
    if EPISODE_SECONDS is None:
        return None
    try:
        info = os.stat(path)
    except OSError:
        return EPISODE_SECONDS
    size = info.st_size if stat.S_ISREG(info.st_mode) else 0
    return EPISODE_SECONDS + SECONDS_PER_MB * min(size, MAX_OWL_BYTES) / 1e6


@contextmanager
def time_limit(path: str | Path, seconds: float | None = None) -> Iterator[None]:
    """Raise :class:`LogError` if the block runs longer than ``seconds`` (default: :func:`episode_budget` of ``path``).

    Uses ``SIGALRM``, so it
    applies in a process's main thread (the CLI, worker processes) and nowhere else.
    """
    seconds = episode_budget(path) if seconds is None else seconds
    if not seconds or threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def expire(signum, frame):
        raise _Timeout

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    except _Timeout:
        raise LogError(
            path, "episode", f"reading took longer than {seconds:g} s, the limit for one episode; skipped"
        ) from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
