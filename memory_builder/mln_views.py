"""A memory's two MLNs, as two views of one interface (thesis 4.6; 6.2, footnote 4).

The counts of a memory give two MLNs:

* the **task MLN** of the final design (listing 4.25): what a plan asks about
  a task, weighed by the memory's weight mode (:mod:`weight_modes`);
* the **task-less MLN**: designators alone, for questions that name no task,
  always in closed form (it has no outcomes).

Both are an :class:`MLNView`: their predicates and files, their formulas'
counts as the files show them (numbers binned under back-off weights), the
formulas with their weights, and the texts of their ``.mln`` and ``.db``
files.  A view computes from the memory's state and keeps what it computed
until the memory changes (:meth:`MLNView.forget`).

    >>> from memory_builder.memory import Memory
    >>> memory = Memory("/nonexistent")                 # an empty memory, never saved
    >>> [view.name for view in memory.views], len(memory.task_mln.counts())
    (['task', 'task-less'], 0)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from .memory_state import MemoryState
from .mln_design import (
    PREDICATES,
    TASKLESS_PREDICATES,
    formula_order,
    task_database,
    task_formula,
    taskless_database,
    taskless_formula,
)
from .weight_modes import BACKOFF, CLOSED, STRATEGIES, ClosedForm

MEMORY_FILE = "memory.json"
MLN_FILE, TASKLESS_MLN_FILE = "memory.mln", "memory-taskless.mln"
DB_FILE, TASKLESS_DB_FILE = "training.db", "training-taskless.db"


class MLNView:
    """One of a memory's MLNs (module docstring)."""

    #: "task" or "task-less"
    name: str
    #: what the MLN file's first line calls it
    kind: str
    predicates: tuple[str, ...]
    mln_file: str
    db_file: str

    def __init__(self, memory: MemoryState) -> None:
        self.memory = memory
        self._counts: Mapping | None = None
        self._weights: tuple[float | None, Mapping] = (None, {})

    #: the memory's attribute that holds the learned counts of the MLN's formulas
    counts_field: str
    #: a formula key as the MLN file writes it, and its training database's atoms
    render_formula: Callable[[Any], str]
    render_database: Callable[[Any], list[str]]

    def raw_counts(self) -> Mapping:
        """Return the learned counts of the MLN's formulas, numbers as learned."""
        return getattr(self.memory, self.counts_field)

    @property
    def weighting(self) -> ClosedForm:
        """The weight strategy of this MLN (:mod:`weight_modes`): the closed form unless a view says otherwise."""
        return CLOSED

    # -- derived values -----------------------------------------------------------
    def forget(self) -> None:
        """Drop what was computed: the memory's counts or bins changed."""
        self._counts = None
        self.forget_weights()

    def forget_weights(self) -> None:
        """Drop the weights computed: the memory's parameters changed."""
        self._weights = (None, {})

    def counts(self) -> Mapping:
        """Return the counts of the MLN's formulas as the files show them.

        Numbers are binned under back-off weights (:mod:`binning`).
        """
        memory = self.memory
        if memory.weight_mode == BACKOFF:
            memory.fit()
        raw = self.raw_counts()
        if not memory.bins:
            return raw
        if self._counts is None:
            self._counts = memory.bins.counts(raw)
        return self._counts

    def formulas(self) -> Iterable:
        """Return the formula keys of the MLN, without computing weights."""
        return self.weighting.formulas(self)

    def formula_weights(self) -> Mapping:
        """Return the weight of every formula key (thesis 4.3, or the fitted modes')."""
        c = self.memory.constant
        if self._weights[0] != c:
            self._weights = (c, self.weighting.formula_weights(self, c))
        return self._weights[1]

    def weights(self) -> dict[str, float]:
        """Return the weight of every formula text."""
        return {self.render_formula(k): w for k, w in self.formula_weights().items()}

    # -- files --------------------------------------------------------------------
    def mln_text(self) -> str:
        """Return the ``.mln`` file: declarations, then every formula with its weight."""
        memory = self.memory
        memory.fit()  # the bins, which the header names, come with the fit
        rule = self.weighting.rule(memory, memory.constant)
        if memory.bins:
            rule += f"; numbers binned ({', '.join(memory.bins.cuts)})"
        lines = [
            f"// robot memory: {self.kind}; generated from {MEMORY_FILE}, do not edit",
            f"// weights: {rule}",
            "",
            "// predicate declarations",
            *self.predicates,
            "",
            "// formulas",
        ]
        # full precision (shortest round-trip repr): probabilities follow the counts to 1e-9
        lines += [
            f"{w!r} {self.render_formula(k)}"
            for k, w in sorted(self.formula_weights().items(), key=lambda item: formula_order(item[0]))
        ]
        return "\n".join(lines) + "\n"

    def db_text(self) -> str:
        """One training database per formula key, preceded by its count."""
        blocks = [f"// count: {n}\n" + "\n".join(self.render_database(k)) for k, n in sorted(self.counts().items())]
        return "\n---\n".join(blocks) + "\n"

    @property
    def mln_path(self) -> Path:
        """The MLN file in the memory's current generation."""
        return self.memory.generation / self.mln_file

    @property
    def db_path(self) -> Path:
        """The training databases' file in the memory's current generation."""
        return self.memory.generation / self.db_file

    def load_mln(self) -> Any:
        """Load the MLN file as a pracmln ``MLN`` (PRACGrammar, first-order logic)."""
        import pracmln_fastexact  # noqa: F401  (the compatibility layer, before pracmln)

        from pracmln import MLN

        return MLN.load(str(self.mln_path), logic="FirstOrderLogic", grammar="PRACGrammar")

    def load_databases(self) -> list:
        """Load the distinct training databases as pracmln ``Database`` objects."""
        import pracmln_fastexact  # noqa: F401

        from pracmln import Database

        return Database.load(self.load_mln(), str(self.db_path))


class TaskMLN(MLNView):
    """The final design's task MLN, weighed by the memory's weight mode."""

    name, kind = "task", "task MLN (thesis 4.6)"
    predicates, mln_file, db_file = tuple(PREDICATES), MLN_FILE, DB_FILE
    counts_field = "task_counts"
    render_formula = staticmethod(task_formula)
    render_database = staticmethod(task_database)

    @property
    def weighting(self) -> ClosedForm:
        """The strategy of the memory's weight mode."""
        return STRATEGIES[self.memory.weight_mode]


class TasklessMLN(MLNView):
    """The task-less MLN: property pairs of designators, in closed form."""

    name, kind = "task-less", "task-less MLN (thesis 6.2, footnote 4)"
    predicates, mln_file, db_file = tuple(TASKLESS_PREDICATES), TASKLESS_MLN_FILE, TASKLESS_DB_FILE
    counts_field = "taskless_counts"
    render_formula = staticmethod(taskless_formula)
    render_database = staticmethod(taskless_database)
