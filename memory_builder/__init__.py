"""memory_builder: CRAM plan logs to a lifelong-learned MLN memory (thesis 4.3, 4.6, 6.2).

Public API::

    learn(paths, memory_dir, *, constant=None, keep_goal_perform=False,
          on_error="skip", progress=False, jobs=None, strict=False) -> LearnSummary
    learn_sources([EpisodeSource(owl, designators_or_uri)], memory_dir, LearnOptions(...)) -> LearnSummary
    Memory.open(memory_dir) -> Memory      # NotAMemoryError if there is none
    merge(memory_a_dir, memory_b_dir, out_dir) -> Memory
    quote(text) / unquote(constant)        # the one escaping rule for pracmln constants

Its modules, in the order data flows through them (ARCHITECTURE.md draws it):

* reading -- :mod:`~memory_builder.owl_reader`, :mod:`~memory_builder.xml_guard`,
  :mod:`~memory_builder.files`, :mod:`~memory_builder.format_check`,
  :mod:`~memory_builder.designator_reader`, :mod:`~memory_builder.documents`,
  :mod:`~memory_builder.neem_sources`, :mod:`~memory_builder.neem_reader`,
  :mod:`~memory_builder.episodes` (one episode), :mod:`~memory_builder.episode_readers` (many);
* the task tree -- :mod:`~memory_builder.designator`, :mod:`~memory_builder.task_tree`,
  :mod:`~memory_builder.normalise`;
* counting -- :mod:`~memory_builder.training`, :mod:`~memory_builder.running_counts`,
  :mod:`~memory_builder.run_identity`, :mod:`~memory_builder.novelty`;
* weights -- :mod:`~memory_builder.mln_design`, :mod:`~memory_builder.weights`,
  :mod:`~memory_builder.logistic`, :mod:`~memory_builder.calibration`,
  :mod:`~memory_builder.binning`, :mod:`~memory_builder.backoff`,
  :mod:`~memory_builder.weight_modes` (one strategy per mode);
* the memory -- :mod:`~memory_builder.memory` (its state), :mod:`~memory_builder.memory_codec`
  (memory.json), :mod:`~memory_builder.mln_views` (the task and the task-less MLN),
  :mod:`~memory_builder.memory_schema`, :mod:`~memory_builder.storage`,
  :mod:`~memory_builder.project`, :mod:`~memory_builder.formula_store` (formulas.sqlite, what queries open),
  :mod:`~memory_builder.escaping`;
* driving -- :mod:`~memory_builder.learning`, :mod:`~memory_builder.fleet`,
  :mod:`~memory_builder.cli`, :mod:`~memory_builder.machine` (the cores to use);
* writing logs -- :mod:`~memory_builder.log_writer`.

"log format §N" and "Q1"-"Q19" in its docstrings are the sections and
quirks of docs/log-format.md.  Importing it does not import pracmln: only the MLN views' ``load_mln`` and
``load_databases`` (:mod:`memory_builder.mln_views`) need it (and apply the compatibility layer); the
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
    "EpisodeSkipped": "episode_readers",
    "EpisodeSource": "episodes",
    "LearnOptions": "learning",
    "LearnSummary": "learning",
    "UnresolvedDesignators": "learning",
    "find_episodes": "episodes",
    "learn": "learning",
    "learn_sources": "learning",
    "Memory": "memory",
    "merge": "memory",
}

if TYPE_CHECKING:
    from .episode_readers import EpisodeSkipped
    from .episodes import EpisodeSource, find_episodes
    from .learning import LearnOptions, LearnSummary, UnresolvedDesignators, learn, learn_sources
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
