"""The exceptions of memory_builder."""

from __future__ import annotations

from pathlib import Path


class LogError(ValueError):
    """A plan log (OWL file or designator documents) that cannot be learned.

    The message names the file and the offending element (log format §6: the reader
    reports per episode).
    """

    def __init__(self, path: str | Path, element: str, problem: str) -> None:
        self.path, self.element, self.problem = str(path), element, problem
        super().__init__(f"{self.path}: {element}: {problem}")

    def __reduce__(self):  # survives pickling (episodes are read in worker processes)
        """Return how to rebuild the error: its class and its path, element and problem."""
        return type(self), (self.path, self.element, self.problem)


class NotAMemoryError(FileNotFoundError):
    """The directory does not exist or holds no memory (no ``memory.json``)."""


class MemoryFormatError(ValueError):
    """A memory's ``memory.json`` is unreadable or of an unknown format version."""
