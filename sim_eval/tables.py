"""The data of thesis tables 7.1 and 7.2: objects and their storage locations.

Table 7.1 lists, for every object type, the location types it may be stored
at; table 7.2 lists the locations with their preposition, type, name and the
range of positions objects are spawned in (section 7.1.1).  Both are plain
data here so that an experiment can use other tables (``Tables`` is what the
sampler and the protocol take); :data:`THESIS_TABLES` holds the thesis's.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ObjectType:
    """One row of table 7.1: an object type and its possible location types."""

    name: str  #: lower case as in the thesis, e.g. ``pancake-maker``
    location_types: tuple[str, ...]

    @property
    def symbol(self) -> str:
        """The CRAM keyword as it appears in logs, e.g. ``PANCAKE-MAKER``."""
        return self.name.upper()


@dataclass(frozen=True)
class Location:
    """One row of table 7.2: a storage location and its spawn range (metres, map frame)."""

    preposition: str  #: ``in`` or ``on``; the location designator's key
    type: str  #: e.g. ``Drawer``, ``CounterTop``
    name: str  #: e.g. ``drawer_island_left_upper``
    x: tuple[float, float]
    y: tuple[float, float]
    z: float  #: height of the supporting surface

    @property
    def key(self) -> str:
        """The key of the location designator property naming the type (``IN``/``ON``)."""
        return self.preposition.upper()


@dataclass(frozen=True)
class Tables:
    """Tables 7.1 and 7.2 together; the rows of 7.2 are kept in table order."""

    objects: tuple[ObjectType, ...]
    locations: tuple[Location, ...]

    def __post_init__(self) -> None:
        """Check that every object's location types are in table 7.2 (ValueError if not)."""
        known = {loc.type for loc in self.locations}
        for obj in self.objects:
            missing = set(obj.location_types) - known
            if missing:
                raise ValueError(f"{obj.name}: location types {sorted(missing)} not in table 7.2")

    def locations_of_type(self, location_type: str) -> tuple[Location, ...]:
        """Return the rows of table 7.2 of type ``location_type``, in table order."""
        return tuple(loc for loc in self.locations if loc.type == location_type)

    def location(self, name: str) -> Location:
        """Return the row of table 7.2 named ``name`` (KeyError if there is none)."""
        for loc in self.locations:
            if loc.name == name:
                return loc
        raise KeyError(name)

    def has_several(self, location_type: str) -> bool:
        """Whether a location designator of this type needs a ``NAME`` (section 7.1.1)."""
        return len(self.locations_of_type(location_type)) > 1

    def object_type(self, name: str) -> ObjectType:
        """Return the row of table 7.1 named ``name`` (KeyError if there is none)."""
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(name)


THESIS_TABLES = Tables(
    objects=(
        ObjectType("plate", ("Oven", "Drawer", "Dishwasher")),
        ObjectType("fork", ("Drawer", "Dishwasher")),
        ObjectType("knife", ("Drawer", "Dishwasher")),
        ObjectType("mug", ("Drawer", "Dishwasher")),
        ObjectType("pot", ("Oven", "Refrigerator")),
        ObjectType("bowl", ("Oven", "Refrigerator")),
        ObjectType("mondamin", ("Refrigerator", "CounterTop")),
        ObjectType("spatula", ("Drawer", "CounterTop")),
        ObjectType("pancake-maker", ("Drawer", "CounterTop")),
        ObjectType("orange", ("CounterTop", "Refrigerator")),
        ObjectType("apple", ("CounterTop", "Refrigerator")),
        ObjectType("sugar-box", ("CounterTop",)),
        ObjectType("cereal", ("CounterTop",)),
    ),
    locations=(
        Location("in", "Dishwasher", "drawer_sinkblock_dishwasher", (1.40, 1.60), (0.10, 0.25), 0.25),
        Location("in", "Drawer", "drawer_island_left_upper", (-0.75, -0.55), (0.85, 1.00), 0.55),
        Location("in", "Drawer", "drawer_island_right_upper", (-0.75, -0.55), (2.45, 2.60), 0.55),
        Location("in", "Oven", "drawer_oven_upper", (1.30, 1.50), (1.80, 2.00), 0.95),
        Location("in", "Refrigerator", "drawer_fridge_upper", (1.35, 1.60), (-1.10, -0.95), 0.60),
        Location("on", "CounterTop", "kitchen_island_counter_top", (-1.30, -1.00), (0.60, 2.80), 0.95),
        Location("on", "CounterTop", "kitchen_sink_block_counter_top", (1.40, 1.50), (-0.50, 1.10), 0.95),
    ),
)

#: Where every object is displaced to (section 7.1.1): the location designator's
#: type and name, as the semantic map of the IAI kitchen calls it.
TARGET_LOCATION_TYPE = "Cupboard"
TARGET_LOCATION_NAME = "pancake_table"
