"""The formula index read from a generation's ``formulas.sqlite`` (docs/queries.md, "Opening").

:mod:`queries.formula_index` builds its index from every formula of the
memory, so opening a memory costs what its whole life wrote.  A save also
writes the formulas into an SQLite database (:mod:`memory_builder.formula_store`);
:class:`SavedTaskIndex` and :class:`SavedTasklessIndex` select from it the
formulas a question can make true, with the same rules as the indexes built
in memory (they share :mod:`queries.formula_index`'s selection, only the
groups are read from the database), and give their weights.  Opening reads
a few rows; a question reads the rows of its task, goal pattern and
properties.  ``tests/queries/test_formula_index.py`` checks that the answers
are those of the whole MLN to 1e-9.

    >>> store = FormulaStore("kitchen-memory/current/formulas.sqlite")    # doctest: +SKIP
    >>> SavedTaskIndex(store).select(question)                            # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import urllib.parse
import weakref
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from memory_builder import MemoryFormatError
from memory_builder.escaping import quote
from memory_builder.formula_store import GOAL, NONE, PAIR, SINGLE, STORE_VERSION, TASK_VIEW, TASKLESS_VIEW
from memory_builder.mln_design import GoalFormula, Property, SingleFormula, TaskFormula, TasklessFormula

from .formula_index import PROPERTY_DOMAINS, TASK_DOMAINS, Formula, Named, TaskIndex, TasklessIndex
from .question import Question

#: the columns a formula is read from
COLUMNS = "kind, name, failure, pattern, parameter, k1, v1, k2, v2, weight, count"
#: how many formulas' weights and counts are kept between questions (then it starts again)
KEPT_FORMULAS = 200_000
#: how many texts' numbers, and answers to whether a property is known, are kept (then it starts again):
#: a question with a value never seen adds one of each, so a service asked such questions without end
#: would otherwise grow without end
KEPT_TEXTS = 10_000
#: rows read at a time when a search may stop early
PAGE = 1_000


class FormulaStore:
    """One ``formulas.sqlite``, read only (module docstring).

    :class:`~memory_builder.MemoryFormatError` naming the file if it is not a
    formula store of this version.  Safe to use from several threads, and in
    a process forked after opening: each process opens its own connection,
    and if later saves have removed the generation by then, reads the file
    from the descriptor held since the store was opened into memory.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._pid = -1
        #: the file, held open: a process forked later, once later saves have removed the generation,
        #: reads it from this descriptor
        try:
            self._fd = os.open(self.path, os.O_RDONLY)
        except OSError as exc:
            raise self.damaged(exc) from None
        weakref.finalize(self, os.close, self._fd)
        self._connection: sqlite3.Connection | None = None
        self._texts: dict[int, str] = {}  # as many as the file has
        #: the number of each text asked about lately (None: no formula names it), weight and count of the
        #: formulas read lately, the formulas of the searches made lately, and whether a property is known
        #: (kept until :meth:`start_question` finds them too many)
        self._ids: dict[str, int | None] = {}
        self._kept: dict[Formula, tuple[float, int]] = {}
        self._found: dict[tuple, list[Formula]] = {}
        self._known: dict[tuple[int, Property], bool] = {}
        rows = self._rows("SELECT key, value FROM meta", ())  # names the file if SQLite cannot read it
        try:
            meta = {key: json.loads(value) for key, value in rows}
        except ValueError as exc:
            raise self.damaged(exc) from None
        if meta.get("version") != STORE_VERSION:
            raise MemoryFormatError(
                f"{self.path}: a formula store of version {meta.get('version')}, not {STORE_VERSION}"
            )
        self.meta: dict[str, Any] = meta

    def damaged(self, exc: Exception) -> MemoryFormatError:
        """Return the error for a store that cannot be read."""
        return MemoryFormatError(
            f"{self.path}: not a readable formula store ({exc}); the memory is damaged: "
            f"run 'robot-memory learn --memory DIR' to regenerate it from memory.json"
        )

    def _db(self) -> sqlite3.Connection:
        if self._pid != os.getpid():  # a connection is never used across fork
            uri = f"file:{urllib.parse.quote(str(self.path))}?mode=ro&immutable=1"
            try:
                self._connection = sqlite3.connect(uri, uri=True, check_same_thread=False)
                self._connection.execute("SELECT 1 FROM meta LIMIT 1")
            except sqlite3.OperationalError:
                if self.path.exists():
                    raise
                self._connection = self._from_descriptor()
            self._pid = os.getpid()
        assert self._connection is not None
        return self._connection

    def _from_descriptor(self) -> sqlite3.Connection:
        """Return a connection to a copy in memory of the file held open (saves removed its generation)."""
        size = os.fstat(self._fd).st_size
        data = os.pread(self._fd, size, 0)
        connection = sqlite3.connect(":memory:", check_same_thread=False)
        connection.deserialize(data)
        return connection

    def _rows(self, sql: str, parameters: Sequence[Any]) -> list[tuple]:
        with self._lock:
            try:
                return self._db().execute(sql, parameters).fetchall()
            except sqlite3.Error as exc:
                raise self.damaged(exc) from None

    # -- texts ----------------------------------------------------------------------
    def id_of(self, text: str) -> int | None:
        """Return the number of a text, None if no formula names it."""
        if text not in self._ids:
            found = self._rows("SELECT id FROM texts WHERE text = ?", (text,))
            self._ids[text] = found[0][0] if found else None
        return self._ids[text]

    def _learn_texts(self, ids: Iterable[int]) -> None:
        missing = sorted({i for i in ids if i != NONE and i not in self._texts})
        for start in range(0, len(missing), 900):  # SQLite's limit of parameters
            chunk = missing[start : start + 900]
            marks = ",".join("?" * len(chunk))
            self._texts.update(self._rows(f"SELECT id, text FROM texts WHERE id IN ({marks})", chunk))

    # -- formulas -------------------------------------------------------------------
    def formulas(self, view: int, where: str, parameters: Sequence[Any], limit: int = -1) -> list[Formula]:
        """Return the formulas of ``view`` whose rows satisfy ``where``, keeping their weights and counts.

        At most ``limit`` of them, if it is not negative.
        """
        search = (view, where, *parameters, limit)
        found = self._found.get(search)
        if found is None:
            sql = f"SELECT {COLUMNS} FROM formulas WHERE view = ? AND {where} LIMIT ?"  # in the index's order
            found = self._found[search] = self._formulas(view, self._rows(sql, search[:1] + search[2:]))
        return found

    def _formulas(self, view: int, rows: list[tuple]) -> list[Formula]:
        self._learn_texts(i for row in rows for i in row[1:9])
        t = self._texts.__getitem__
        out: list[Formula] = []
        for kind, name, failure, pattern, parameter, k1, v1, k2, v2, weight, count in rows:
            f: Formula
            if view == TASKLESS_VIEW:
                f = TasklessFormula((t(k1), t(v1)), (t(k2), t(v2)))
            elif kind == PAIR:
                f = TaskFormula(
                    t(name), t(failure), t(pattern), t(parameter), TasklessFormula((t(k1), t(v1)), (t(k2), t(v2)))
                )
            elif kind == SINGLE:
                f = SingleFormula(t(name), t(failure), t(pattern), t(parameter), (t(k1), t(v1)))
            else:
                f = GoalFormula(t(name), t(failure), t(pattern))
            self._kept[f] = (weight, count)
            out.append(f)
        return out

    def pages(self, view: int, where: str, parameters: Sequence[Any]) -> Iterator[Formula]:
        """Yield the formulas of ``view`` whose rows satisfy ``where``, :data:`PAGE` rows at a time."""
        last = 0
        while True:
            rows = self._rows(
                f"SELECT rowid, {COLUMNS} FROM formulas WHERE view = ? AND rowid > ? AND {where} "
                "ORDER BY rowid LIMIT ?",
                (view, last, *parameters, PAGE),
            )
            if not rows:
                return
            last = rows[-1][0]
            yield from self._formulas(view, [row[1:] for row in rows])

    def start_question(self) -> None:
        """Forget what was kept of earlier questions, if it is much (a question's stays until the next).

        The searches, weights and counts start again past :data:`KEPT_FORMULAS`
        formulas; the numbers of texts and the known properties past
        :data:`KEPT_TEXTS` entries.
        """
        if len(self._kept) > KEPT_FORMULAS:
            self._kept.clear()
            self._found.clear()
        if max(len(self._ids), len(self._known)) > KEPT_TEXTS:
            self._ids.clear()
            self._known.clear()

    def weight(self, formula: Formula) -> float:
        """Return the weight of a formula read since :meth:`start_question`."""
        return self._kept[formula][0]

    def count(self, formula: Formula) -> int:
        """Return the learned count of a formula read since :meth:`start_question` (0 if none)."""
        return self._kept[formula][1]

    def domains(self, view: int, names: Sequence[str]) -> dict[str, list[str]]:
        """Return the constants of the view's formulas, quoted, by domain (all of ``names``)."""
        out: dict[str, list[str]] = {name: [] for name in names}
        rows = self._rows(
            "SELECT d.domain, t.text FROM domains d JOIN texts t ON t.id = d.text WHERE d.view = ?", (view,)
        )
        for name, text in rows:
            out.setdefault(name, []).append(quote(text))
        return {name: sorted(values) for name, values in out.items()}

    def knows(self, view: int, prop: Property) -> bool:
        """Return whether a formula of the view has the property ``prop``."""
        known = self._known.get((view, prop))
        if known is None:
            key, value = (self.id_of(text) for text in prop)
            sql = "SELECT 1 FROM properties WHERE view = ? AND k = ? AND v = ?"
            known = key is not None and value is not None and bool(self._rows(sql, (view, key, value)))
            self._known[(view, prop)] = known
        return known

    def properties(self, view: int) -> frozenset[Property]:
        """Return every property of the view's formulas."""
        rows = self._rows(
            "SELECT tk.text, tv.text FROM properties p JOIN texts tk ON tk.id = p.k JOIN texts tv ON tv.id = p.v "
            "WHERE p.view = ?",
            (view,),
        )
        return frozenset((key, value) for key, value in rows)


class _SavedGroup:
    """The formulas of one task, goal pattern and parameter key in a store (a ``formula_index._Group``)."""

    def __init__(self, store: FormulaStore, view: int, ids: tuple[int, int, int]) -> None:
        self.store, self.view = store, view
        self.where, self.ids = "name = ? AND pattern = ? AND parameter = ?", ids

    def _read(self, where: str, parameters: Sequence[Any]) -> list[Any]:
        return self.store.formulas(self.view, f"{self.where} AND {where}", (*self.ids, *parameters))

    def every(self) -> Sequence[Named]:
        return self._read("kind IN (?, ?)", (PAIR, SINGLE))

    def with_property(self, prop: Property) -> Sequence[Named]:
        key, value = (self.store.id_of(text) for text in prop)
        if key is None or value is None:
            return []
        first = self._read("k1 = ? AND v1 = ? AND kind IN (?, ?)", (key, value, PAIR, SINGLE))
        return first + self._read("k2 = ? AND v2 = ? AND kind = ?", (key, value, PAIR))

    def with_pair(self, pair: TasklessFormula | Property) -> Sequence[Named]:
        if not isinstance(pair, TasklessFormula):  # a property: its single-property formulas
            key, value = (self.store.id_of(text) for text in pair)
            if key is None or value is None:
                return []
            return self._read("k1 = ? AND v1 = ? AND kind = ?", (key, value, SINGLE))
        ids = [self.store.id_of(text) for prop in pair for text in prop]
        if None in ids:
            return []
        k1, v1, k2, v2 = ids
        return self._read("kind = ? AND k1 = ? AND v1 = ? AND k2 = ? AND v2 = ?", (PAIR, k1, v1, k2, v2)) + self._read(
            "kind = ? AND k1 = ? AND v1 = ? AND k2 = ? AND v2 = ?", (PAIR, k2, v2, k1, v1)
        )

    def single_formulas(self) -> Sequence[SingleFormula]:
        return self._read("kind = ?", (SINGLE,))


class _Saved:
    """What both saved indexes add to the built ones: the store behind them."""

    store: FormulaStore
    view: int
    domain_names: Sequence[str]

    def _attach(self, store: FormulaStore, view: int, domain_names: Sequence[str]) -> None:
        self.store, self.view, self.domain_names = store, view, domain_names
        self._domains: dict[str, list[str]] | None = None
        self._keys: set[str] | None = None

    def properties(self) -> frozenset[Property]:
        return self.store.properties(self.view)

    def knows(self, prop: Property) -> bool:
        return self.store.knows(self.view, prop)

    def keys(self) -> set[str]:
        if self._keys is None:
            self._keys = {key for key, _ in self.properties()}
        return self._keys

    def _full_domains(self) -> dict[str, list[str]]:
        if self._domains is None:
            self._domains = self.store.domains(self.view, self.domain_names)
        return self._domains

    def select(self, question: Question, extra: Sequence[Any] = ()) -> list[Formula] | None:
        self.store.start_question()
        return super().select(question, extra)  # type: ignore[misc]

    def weights(self, formulas: Sequence[Formula]) -> list[float]:
        """Return the weights of formulas this index selected for the question asked last."""
        return [self.store.weight(f) for f in formulas]


class SavedTaskIndex(_Saved, TaskIndex):
    """:class:`~queries.formula_index.TaskIndex` of the task MLN in a store."""

    def __init__(self, store: FormulaStore) -> None:  # the built index's groups are not made
        self._attach(store, TASK_VIEW, TASK_DOMAINS)

    def _ids(self, *texts: str) -> tuple[int, ...] | None:
        ids = tuple(self.store.id_of(text) for text in texts)
        return None if None in ids else ids  # type: ignore[return-value]

    def _group(self, task: str, goal_pattern: str, parameter: str) -> _SavedGroup | None:  # type: ignore[override]
        ids = self._ids(task, goal_pattern, parameter)
        return None if ids is None else _SavedGroup(self.store, TASK_VIEW, ids)  # type: ignore[arg-type]

    def _goals(self, task: str, goal_pattern: str) -> Sequence[GoalFormula]:
        ids = self._ids(task, goal_pattern)
        if ids is None:
            return []
        return self.store.formulas(TASK_VIEW, "kind = ? AND name = ? AND pattern = ?", (GOAL, *ids))  # type: ignore[return-value]

    def _witness(self, question: Question) -> Formula | None:
        ids = self._ids(question.task or "", question.goal_pattern or "") or (NONE, NONE)
        found = self.store.formulas(TASK_VIEW, "kind != ? AND NOT (name = ? AND pattern = ?)", (GOAL, *ids), 1)
        return found[0] if found else None

    def count(self, formula: Formula) -> int:
        """Return the learned count of a formula :meth:`pairs_with` gave."""
        return self.store.count(formula)


class SavedTasklessIndex(_Saved, TasklessIndex):
    """:class:`~queries.formula_index.TasklessIndex` of the task-less MLN in a store."""

    def __init__(self, store: FormulaStore) -> None:  # the built index's group is not made
        self._attach(store, TASKLESS_VIEW, PROPERTY_DOMAINS)
        self.group = _SavedGroup(store, TASKLESS_VIEW, (NONE, NONE, NONE))  # type: ignore[assignment]

    def _witness(self, question: Question) -> Formula | None:
        from .formula_index import _pair_fits

        designators = [list(d.properties) for d in question.designators]
        return next(
            (f for f in self.store.pages(TASKLESS_VIEW, "1", ()) if not any(_pair_fits(f, o) for o in designators)),  # type: ignore[arg-type]
            None,
        )
