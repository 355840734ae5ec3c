"""Sampling the kitchens of the evaluation (thesis section 7.1.1).

Every kitchen holds the same furniture; kitchens differ in their objects.
Per object, in this order: the object type uniformly from table 7.1; in test
kitchens a dummy key and a dummy value, each uniformly from a population of
five; the location type uniformly from the object's location types; the
location name uniformly from the table 7.2 rows of that type; the position
uniformly in that row's x and y range at its height z; the orientation is
always (0, 0, 0, 1).  One generator seeded with the experiment's seed (0 in
the thesis) draws all kitchens in turn, training kitchens first.

Unlike the thesis's sampler, this one keeps objects apart: a position at
which the object would touch an object drawn before it in the same kitchen,
or a furniture part other than its support (:func:`sim_eval.geometry.free_of`),
is drawn again, up to :data:`POSITION_TRIES` times; then the location (type
and name) is drawn again, up to :data:`LOCATION_TRIES` times; only when no
location of its types has room left (table 7.2's ranges are small: one pot
fills the oven's, two the fridge's) is the object's type drawn again.  Types
stay uniform but for pots, which make 5.9 % of 4,000 sampled objects instead
of 7.7 %.  The dummy property is drawn first, once per object.

A *training object designator* holds the type (and in test kitchens the dummy
property) plus a location designator with the preposition's key (``ON`` or
``IN``) and, where the location type has several locations, a ``NAME``
(listings 7.1, 7.2).  The *test object designator* is the same without the
location.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np

from memory_builder.designator import Designator
from sim_eval.geometry import Point, free_of
from sim_eval.tables import THESIS_TABLES, Tables

#: Populations of the dummy property of test designators (listing 7.2).
DUMMY_KEYS: tuple[str, ...] = tuple(f"DUMMY-KEY-{i}" for i in range(5))
DUMMY_VALUES: tuple[str, ...] = tuple(f"dummy-val-{i}" for i in range(5))
ORIENTATION: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
#: Positions are rounded like the poses of listing 7.1 (four decimals).
POSITION_DECIMALS = 4
#: Positions drawn at one location before the location is drawn again.
POSITION_TRIES = 50
#: Locations drawn for one type before the type is drawn again.
LOCATION_TRIES = 20
#: Types drawn for one object before the kitchen is declared too full.
TYPE_TRIES = 20


@dataclass(frozen=True)
class SampledObject:
    """One object of a kitchen: what it is, where it is, how the plans name it."""

    index: int
    type: str  #: table 7.1 name, e.g. ``pancake-maker``
    location: str  #: table 7.2 name, e.g. ``drawer_island_left_upper``
    position: tuple[float, float, float]
    dummy: tuple[str, str] | None = None  #: (key, value) in test kitchens
    orientation: tuple[float, float, float, float] = ORIENTATION

    def training_designator(self, tables: Tables = THESIS_TABLES) -> Designator:
        """Return the object designator with its location designator (listings 7.1, 7.2)."""
        return self.test_designator(tables).with_property("AT", location_designator(self.location, tables))

    def test_designator(self, tables: Tables = THESIS_TABLES) -> Designator:
        """The object designator without a location (listing 7.2, last designator)."""
        props: list[tuple[str, str]] = [("TYPE", tables.object_type(self.type).symbol)]
        if self.dummy is not None:
            props.append(self.dummy)
        return Designator("object", tuple(props))

    def to_json(self) -> dict[str, Any]:
        """Return the object as a JSON-ready dict (what :meth:`from_json` reads)."""
        return {
            "index": self.index,
            "type": self.type,
            "location": self.location,
            "position": list(self.position),
            "orientation": list(self.orientation),
            "dummy": list(self.dummy) if self.dummy else None,
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> SampledObject:
        """Rebuild an object from what :meth:`to_json` wrote."""
        # the lengths are those to_json wrote (3, 2 and 4 items); they are not checked here
        return cls(
            index=int(data["index"]),
            type=data["type"],
            location=data["location"],
            position=cast(tuple[float, float, float], tuple(float(v) for v in data["position"])),
            dummy=cast(tuple[str, str], tuple(data["dummy"])) if data.get("dummy") else None,
            orientation=cast(tuple[float, float, float, float], tuple(float(v) for v in data["orientation"])),
        )


@dataclass(frozen=True)
class Kitchen:
    """One sampled kitchen: an identifier, its role and its objects."""

    name: str  #: e.g. ``train-00``, ``test-03``
    test: bool
    objects: tuple[SampledObject, ...] = field(default_factory=tuple)

    def to_json(self) -> dict[str, Any]:
        """Return the kitchen and its objects as a JSON-ready dict (what :meth:`from_json` reads)."""
        return {"name": self.name, "test": self.test, "objects": [o.to_json() for o in self.objects]}

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> Kitchen:
        """Rebuild a kitchen and its objects from what :meth:`to_json` wrote."""
        return cls(data["name"], bool(data["test"]), tuple(SampledObject.from_json(o) for o in data["objects"]))


def location_designator(name: str, tables: Tables = THESIS_TABLES) -> Designator:
    """Return the location designator of a table 7.2 row: ``(ON|IN type)`` [+ ``(NAME name)``]."""
    loc = tables.location(name)
    props: list[tuple[str, str]] = [(loc.key, loc.type)]
    if tables.has_several(loc.type):
        props.append(("NAME", loc.name))
    return Designator("location", tuple(props))


def sample_object(
    rng: np.random.Generator,
    index: int,
    test: bool,
    tables: Tables = THESIS_TABLES,
    others: Sequence[SampledObject] = (),
) -> SampledObject:
    """Draw one object by the rules of section 7.1.1, apart from ``others`` (see the module docstring)."""
    dummy = None
    if test:
        dummy = (DUMMY_KEYS[int(rng.integers(len(DUMMY_KEYS)))], DUMMY_VALUES[int(rng.integers(len(DUMMY_VALUES)))])
    placed = [(o.type, o.position) for o in others]
    for _ in range(TYPE_TRIES):
        obj = tables.objects[int(rng.integers(len(tables.objects)))]
        for _ in range(LOCATION_TRIES):
            location_type = obj.location_types[int(rng.integers(len(obj.location_types)))]
            candidates = tables.locations_of_type(location_type)
            loc = candidates[int(rng.integers(len(candidates)))]
            for _ in range(POSITION_TRIES):
                x = round(float(rng.uniform(*loc.x)), POSITION_DECIMALS)
                y = round(float(rng.uniform(*loc.y)), POSITION_DECIMALS)
                position: Point = (x, y, loc.z)
                if free_of(obj.name, position, placed):
                    return SampledObject(index, obj.name, loc.name, position, dummy)
    raise ValueError(f"no room left for object {index} in the kitchen")


def sample_kitchens(
    n_train: int = 20, n_test: int = 5, n_objects: int = 10, seed: int = 0, tables: Tables = THESIS_TABLES
) -> list[Kitchen]:
    """Sample the kitchens of the evaluation: ``n_train`` training kitchens, then ``n_test`` test kitchens."""
    rng = np.random.default_rng(seed)
    kitchens = []
    for k in range(n_train + n_test):
        test = k >= n_train
        name = f"test-{k - n_train:02d}" if test else f"train-{k:02d}"
        objects: list[SampledObject] = []
        for i in range(n_objects):
            objects.append(sample_object(rng, i, test, tables, objects))
        kitchens.append(Kitchen(name, test, tuple(objects)))
    return kitchens


def save_kitchens(kitchens: list[Kitchen], path: Path) -> None:
    """Write the kitchens to ``path`` as JSON (read back by :func:`load_kitchens`)."""
    path.write_text(json.dumps([k.to_json() for k in kitchens], indent=1) + "\n")


def load_kitchens(path: Path) -> list[Kitchen]:
    """Read the kitchens that :func:`save_kitchens` wrote to ``path``."""
    return [Kitchen.from_json(k) for k in json.loads(path.read_text())]
