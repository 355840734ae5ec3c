"""What the parts of a memory see of it: its state, and an MLN view's counts and weights.

:class:`~memory_builder.memory.Memory` holds a memory's state; its MLN views
(:mod:`mln_views`), weight strategies (:mod:`weight_modes`) and memory.json
codec (:mod:`memory_codec`) read and write it through :class:`MemoryState`,
and a strategy weighs a view through :class:`WeighedView`.  These protocols
are what those modules need, so that none of them imports the modules that
use it (data flows one way: the memory uses its parts, not the other way).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol

from .backoff import Parameters
from .binning import Bins
from .mln_design import GoalFormula, TaskFormula


class MemoryState(Protocol):
    """A memory's state (the attributes of :class:`~memory_builder.memory.Memory`)."""

    generation: Path
    digests: dict[str, str]
    user_constant: float | None
    dropped_contexts: tuple[str, ...] | None
    episodes: dict[str, Any]
    task_counts: Counter
    taskless_counts: Counter
    examples: Counter
    examples_complete: bool
    weight_mode: str
    prior_variance: float
    parameters: dict[TaskFormula | GoalFormula, float]
    backoff: Parameters
    bins: Bins
    stale: set[tuple[str, str]] | None

    @property
    def constant(self) -> float:
        """The c of ``w = c + ln(count)``."""
        ...

    def fit(self) -> None:
        """Fit the weight mode's parameters of the goals with new tasks."""
        ...

    def forget_derived(self) -> None:
        """Drop what the views computed."""
        ...

    def stats(self) -> dict[str, Any]:
        """Return the summary memory.json keeps."""
        ...


class WeighedView(Protocol):
    """An MLN view as a weight strategy reads it."""

    memory: MemoryState

    def counts(self) -> Mapping:
        """Return the counts of the MLN's formulas as the files show them."""
        ...

    def formula_weights(self) -> Mapping:
        """Return the weight of every formula key."""
        ...
