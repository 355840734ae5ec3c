"""The formulas of both MLNs as an SQLite database, saved with every generation (docs/queries.md, "Opening").

Opening a memory for questions used to read ``memory.json`` and build the
formula index of :mod:`queries.formula_index` from every formula: a cost
that grows with the memory's whole life.  A save therefore also writes
``formulas.sqlite``: every formula of the task and the task-less MLN with
its weight and count, looked up by task, goal pattern, parameter key and
property, and the domains of their constants.  :mod:`queries.saved_index`
asks it for the formulas a question can make true; nothing else is read.

* It is derived from ``memory.json`` like the MLN files, digest-checked like
  them (:meth:`memory_builder.memory.Memory.damaged`), and written inside the
  generation, so that it always belongs to the counts beside it.
* Every text is stored once (``texts``) and named by its number elsewhere;
  the numbers follow the texts' order, and the rows the formulas' order, so
  that one memory always gives the same bytes.

    >>> from memory_builder.mln_design import GoalFormula
    >>> rows = list(formula_rows(0, {GoalFormula("ACHIEVE", " ", "X"): 2.5}, {}, {"ACHIEVE": 1, " ": 2, "X": 3}))
    >>> rows
    [(0, 2, 1, 2, 3, 0, 0, 0, 0, 0, 2.5, 0)]
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from .mln_design import GoalFormula, SingleFormula, TaskFormula, TasklessFormula, formula_order

FORMULA_STORE_FILE = "formulas.sqlite"
#: the layout's version: a reader refuses others (and the memory's own files answer)
STORE_VERSION = 1
#: ``view``: the task MLN, the task-less MLN
TASK_VIEW, TASKLESS_VIEW = 0, 1
#: ``kind``: a pair formula (of either MLN), a single-property formula, a goal formula
PAIR, SINGLE, GOAL = 0, 1, 2
#: the number standing for no text (a task-less formula's task, a single formula's second property)
NONE = 0

SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE texts (id INTEGER PRIMARY KEY, text TEXT NOT NULL UNIQUE);
CREATE TABLE formulas (
    view INTEGER NOT NULL, kind INTEGER NOT NULL,
    name INTEGER NOT NULL, failure INTEGER NOT NULL, pattern INTEGER NOT NULL, parameter INTEGER NOT NULL,
    k1 INTEGER NOT NULL, v1 INTEGER NOT NULL, k2 INTEGER NOT NULL, v2 INTEGER NOT NULL,
    weight REAL NOT NULL, count INTEGER NOT NULL);
CREATE TABLE domains (view INTEGER NOT NULL, domain TEXT NOT NULL, text INTEGER NOT NULL);
CREATE TABLE properties (view INTEGER NOT NULL, k INTEGER NOT NULL, v INTEGER NOT NULL, PRIMARY KEY (view, k, v))
    WITHOUT ROWID;
"""
#: built after the rows are in (faster, and the same bytes every time)
INDEXES = """
CREATE INDEX formulas_by_first ON formulas (view, name, pattern, parameter, k1, v1);
CREATE INDEX formulas_by_second ON formulas (view, name, pattern, parameter, k2, v2);
CREATE INDEX formulas_by_kind ON formulas (view, name, pattern, parameter, kind);
"""

Formula = TaskFormula | SingleFormula | GoalFormula | TasklessFormula
#: one row of ``formulas``
Row = tuple[int, int, int, int, int, int, int, int, int, int, float, int]


def texts_of(formula: Formula) -> tuple[str, ...]:
    """Return every text a formula names."""
    if isinstance(formula, TaskFormula):
        (k1, v1), (k2, v2) = formula.properties
        return (formula.name, formula.failure, formula.goal_pattern, formula.parameter, k1, v1, k2, v2)
    if isinstance(formula, SingleFormula):
        return (formula.name, formula.failure, formula.goal_pattern, formula.parameter, *formula.property)
    if isinstance(formula, GoalFormula):
        return tuple(formula)
    (k1, v1), (k2, v2) = formula
    return (k1, v1, k2, v2)


def formula_rows(view: int, weights: Mapping[Formula, float], counts: Mapping, ids: Mapping[str, int]) -> Iterator[Row]:
    """Yield the rows of one MLN's formulas, in the MLN file's order."""
    for f in sorted(weights, key=formula_order):
        t = [ids[text] for text in texts_of(f)]
        if isinstance(f, TaskFormula):
            kind, columns = PAIR, t
        elif isinstance(f, SingleFormula):
            kind, columns = SINGLE, [*t, NONE, NONE]
        elif isinstance(f, GoalFormula):
            kind, columns = GOAL, [*t, NONE, NONE, NONE, NONE, NONE]
        else:
            kind, columns = PAIR, [NONE, NONE, NONE, NONE, *t]
        yield (view, kind, *columns, float(weights[f]), int(counts.get(f, 0)))  # type: ignore[misc]


def named_properties(formula: Formula) -> list[tuple[str, str]]:
    """Return the (key, value) properties a formula names: none for a goal formula."""
    if isinstance(formula, GoalFormula):
        return []
    texts = texts_of(formula)
    pairs = texts if isinstance(formula, TasklessFormula) else texts[4:]
    return list(zip(pairs[::2], pairs[1::2]))


def domain_rows(view: int, weights: Mapping[Formula, float], ids: Mapping[str, int]) -> list[tuple[int, str, int]]:
    """Return the constants of one MLN's formulas by pracmln domain (those :mod:`queries.formula_index` gives)."""
    domains: dict[str, set[str]] = {}
    for f in weights:
        if not isinstance(f, TasklessFormula):
            texts = texts_of(f)  # a task formula's first four: name, failure, goal pattern, parameter
            names = ("taskName", "failureName", "goalPattern", "goalParameter")
            for name, text in zip(names if not isinstance(f, GoalFormula) else names[:3], texts):
                domains.setdefault(name, set()).add(text)
        for key, value in named_properties(f):
            domains.setdefault("designatorPropertyKey", set()).add(key)
            domains.setdefault("designatorPropertyValue", set()).add(value)
    return [(view, name, ids[text]) for name in sorted(domains) for text in sorted(domains[name])]


def property_rows(view: int, weights: Mapping[Formula, float], ids: Mapping[str, int]) -> list[tuple[int, int, int]]:
    """Return every (key, value) of one MLN's formulas, as numbers."""
    named = {prop for f in weights for prop in named_properties(f)}
    return sorted((view, ids[key], ids[value]) for key, value in named)


def store_bytes(views: Iterable[tuple[Mapping[Formula, float], Mapping]], meta: Mapping[str, Any]) -> bytes:
    """Return ``formulas.sqlite`` for the (weights, counts) of the task MLN and of the task-less MLN.

    ``meta`` is what a reader needs besides the formulas (JSON values).
    """
    views = list(views)
    texts = sorted({text for weights, _ in views for f in weights for text in texts_of(f)})
    ids = {text: i for i, text in enumerate(texts, start=1)}
    db = sqlite3.connect(":memory:")
    try:
        db.executescript(SCHEMA)
        rows = {"version": STORE_VERSION, **meta}
        db.executemany("INSERT INTO meta VALUES (?, ?)", [(k, json.dumps(v, sort_keys=True)) for k, v in rows.items()])
        db.executemany("INSERT INTO texts VALUES (?, ?)", ((i, text) for text, i in ids.items()))
        for view, (weights, counts) in enumerate(views):
            db.executemany(
                "INSERT INTO formulas VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", formula_rows(view, weights, counts, ids)
            )
            db.executemany("INSERT INTO domains VALUES (?, ?, ?)", domain_rows(view, weights, ids))
            db.executemany("INSERT INTO properties VALUES (?, ?, ?)", property_rows(view, weights, ids))
        db.executescript(INDEXES)
        db.commit()
        return db.serialize()
    finally:
        db.close()
