"""memory_builder: CRAM plan logs to a lifelong-learned MLN memory (thesis 4.3, 4.6, 6.2).

Public API::

    learn(paths, memory_dir, *, constant=None, keep_goal_perform=False,
          on_error="skip", progress=False, jobs=None, strict=False) -> LearnSummary
    learn_sources([EpisodeSource(owl, designators_or_uri)], memory_dir, LearnOptions(...)) -> LearnSummary
    Memory.open(memory_dir) -> Memory      # NotAMemoryError if there is none
    merge(memory_a_dir, memory_b_dir, out_dir) -> Memory
    quote(text) / unquote(constant)        # the one escaping rule for pracmln constants

"log format §N" and "Q1"-"Q19" in its docstrings are the sections and
quirks of docs/log-format.md.  Importing it does not import pracmln: only :meth:`Memory.load_mln` and
:meth:`Memory.load_databases` need it (and apply the compatibility layer); the
learning and memory modules are imported when one of their names is first used.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .designator import Designator
from .errors import LogError, MemoryFormatError, NotAMemoryError
from .escaping import quote, unquote

#: Names imported on first use, by module: reading logs (rdflib, bson) and the
#: memory (numpy) cost a quarter second that ``robot-memory --help`` should not pay.
_LAZY = {
    "EpisodeSkipped": "learning",
    "EpisodeSource": "learning",
    "LearnOptions": "learning",
    "LearnSummary": "learning",
    "UnresolvedDesignators": "learning",
    "find_episodes": "learning",
    "learn": "learning",
    "learn_sources": "learning",
    "Memory": "memory",
    "merge": "memory",
}

if TYPE_CHECKING:
    from .learning import (
        EpisodeSkipped,
        EpisodeSource,
        LearnOptions,
        LearnSummary,
        UnresolvedDesignators,
        find_episodes,
        learn,
        learn_sources,
    )
    from .memory import Memory, merge


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


__all__ = [
    "Designator",
    "EpisodeSkipped",
    "EpisodeSource",
    "LearnOptions",
    "LearnSummary",
    "LogError",
    "Memory",
    "MemoryFormatError",
    "NotAMemoryError",
    "UnresolvedDesignators",
    "find_episodes",
    "learn",
    "learn_sources",
    "merge",
    "quote",
    "unquote",
]
