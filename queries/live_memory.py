"""A memory kept open while ``robot-memory learn`` adds to it (docs/service.md, "Learning while serving").

A save makes a new generation of the memory's directory and switches the
link ``current`` to it atomically (:mod:`memory_builder.storage`).
:class:`LiveMemory` looks at that link every ``poll`` seconds; when it names a
new generation, the new memory is opened and prepared beside the old one and
then swapped in by replacing one reference.  A question asked before the
swap is answered by the old memory, one asked after it by the new one; none
waits for the loading or sees a memory half loaded.  The memory opened is
the one a fresh :class:`~queries.RobotMemory` would open, so its answers are
the same.

    >>> live = LiveMemory("kitchen-memory").start()          # doctest: +SKIP
    >>> live.memory.success_probability("ACHIEVE", "OBJECT-IN-HAND ?OBJ")  # doctest: +SKIP
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any, NamedTuple

from memory_builder import MemoryFormatError, NotAMemoryError, storage

from .robot_memory import RobotMemory

_log = logging.getLogger("queries.service")


class Loaded(NamedTuple):
    """One opened memory and where it came from (swapped as one reference)."""

    memory: RobotMemory
    generation: Path
    loaded_at: float


class LiveMemory:
    """The newest saved memory of a directory (module docstring)."""

    def __init__(self, directory: str | Path, poll: float = 0.5, **options: Any) -> None:
        """Open the memory in ``directory`` now (errors as :class:`RobotMemory`).

        ``options`` go to every :class:`RobotMemory` opened.
        """
        if not poll > 0:
            raise ValueError(f"poll must be a positive number of seconds, not {poll}")
        self.directory = Path(directory)
        self.poll = poll
        self._options = options
        self._loaded = self._open()
        self.reloads = 0
        #: the last generation that could not be opened, and why (tried once)
        self.failed: tuple[Path, str] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def _open(self) -> Loaded:
        memory = RobotMemory(self.directory, **self._options).prepare()
        return Loaded(memory, memory.generation, time.time())

    @property
    def loaded(self) -> Loaded:
        """The memory answering now; read it once per question."""
        return self._loaded

    @property
    def memory(self) -> RobotMemory:
        """The memory answering now (that of :attr:`loaded`)."""
        return self._loaded.memory

    def check(self) -> bool:
        """Open the memory again if a save made a new generation; return True if the new one answers now.

        A generation that cannot be opened is logged and not tried again; the
        memory answering stays.
        """
        current = storage.generation(self.directory)
        if current == self._loaded.generation or (self.failed and self.failed[0] == current):
            return False
        started = time.perf_counter()
        try:
            loaded = self._open()
        except (NotAMemoryError, MemoryFormatError, OSError) as exc:
            self.failed = (current, str(exc))
            _log.warning("%s: the new memory could not be opened, the previous one keeps answering: %s", current, exc)
            return False
        self._loaded = loaded  # one reference: the swap is atomic
        self.reloads += 1
        _log.info(
            "%s: now answering from %s (%d formulas, opened in %.2f s)",
            self.directory,
            loaded.generation.name,
            loaded.memory.formula_count,
            time.perf_counter() - started,
        )
        return True

    def _watch(self) -> None:
        while not self._stop.wait(self.poll):
            try:
                self.check()
            except Exception:  # never let the watcher die: the service would stop learning
                _log.exception("%s: looking for a new memory failed", self.directory)

    def start(self) -> LiveMemory:
        """Watch the directory in a daemon thread until :meth:`stop`."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._watch, name="robot-memory-watch", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        """Stop watching the directory and wait for the watcher thread to end."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
