"""Designator documents from a mongodump BSON file, mongoexport JSON lines or a live MongoDB collection.

The sources are those of log format §2.7; the documents are read as ordered,
duplicate-preserving :class:`Pairs` documents, indexed by ``designator._id``
(log format §3).
"""

from __future__ import annotations

import io
import json
from collections.abc import Callable, Iterable, Iterator, MutableMapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import bson
from bson import json_util
from bson.codec_options import CodecOptions
from bson.errors import BSONError
from bson.raw_bson import RawBSONDocument

from .errors import LogError
from .files import NotRegularFile, TooLarge, read_regular

T = TypeVar("T")


class Pairs(MutableMapping):
    """A document as an ordered list of ``(key, value)`` pairs; keys may repeat.

    ``__setitem__`` appends (so pymongo's decoder, which calls it once per
    element, keeps duplicates, log format §2.7); ``[key]`` gives the first value.
    """

    __slots__ = ("pairs",)

    def __init__(self, pairs: Iterable[tuple[str, Any]] = ()) -> None:
        self.pairs: list[tuple[str, Any]] = list(pairs)

    def __setitem__(self, key: str, value: Any) -> None:
        """Append ``(key, value)``, keeping any earlier value under the same key."""
        self.pairs.append((key, value))

    def __getitem__(self, key: str) -> Any:
        """Return the first value stored under ``key``; KeyError if there is none."""
        for k, v in self.pairs:
            if k == key:
                return v
        raise KeyError(key)

    def __delitem__(self, key: str) -> None:
        """Remove every value stored under ``key``; KeyError if there is none."""
        if key not in self:
            raise KeyError(key)
        self.pairs = [(k, v) for k, v in self.pairs if k != key]

    def __contains__(self, key: object) -> bool:
        """Return whether some value is stored under ``key``."""
        return any(k == key for k, _ in self.pairs)

    def __iter__(self) -> Iterator[str]:
        """Iterate over the keys in order, a repeated key as often as it occurs."""
        return (k for k, _ in self.pairs)

    def __len__(self) -> int:
        """Return the number of pairs (a repeated key counted each time)."""
        return len(self.pairs)

    def __eq__(self, other: object) -> bool:
        """Return whether ``other`` is a :class:`Pairs` with the same pairs in the same order."""
        return isinstance(other, Pairs) and self.pairs == other.pairs

    def __repr__(self) -> str:
        """Return the document as ``Pairs([(key, value), ...])``."""
        return f"Pairs({self.pairs!r})"

    def values_of(self, key: str) -> list[Any]:
        """All values stored under ``key``, in order."""
        return [v for k, v in self.pairs if k == key]


CODEC_OPTIONS = CodecOptions(document_class=Pairs, tz_aware=True)
#: The largest designator dump read for one episode (docs/hardening.md).
MAX_DUMP_BYTES = 256 * 2**20
_JSON_OPTIONS = json_util.JSONOptions(json_mode=json_util.JSONMode.RELAXED, document_class=Pairs, tz_aware=True)


def _json_hook(pairs: list[tuple[str, Any]]) -> Any:
    """Ordered pairs for plain objects, Extended JSON types for ``$`` objects."""
    if pairs and pairs[0][0].startswith("$"):
        return json_util.object_pairs_hook(pairs, _JSON_OPTIONS)
    return Pairs(pairs)


def _read(path: str | Path) -> bytes:
    """Return a designator file's bytes: a regular file of at most :data:`MAX_DUMP_BYTES` (:mod:`files`)."""
    try:
        return read_regular(path, MAX_DUMP_BYTES)
    except (NotRegularFile, TooLarge) as exc:
        raise LogError(path, "file", str(exc).removeprefix(f"{path}: ")) from exc


def read_bson(path: str | Path) -> list[Pairs]:
    """All documents of a mongodump ``.bson`` file (log format §2.7)."""
    data = _read(path)
    try:
        return list(bson.decode_file_iter(io.BytesIO(data), codec_options=CODEC_OPTIONS))
    except (BSONError, ValueError, RecursionError) as exc:
        raise LogError(path, "BSON data", f"corrupt mongodump file ({type(exc).__name__}: {exc})") from exc


def read_json_lines(path: str | Path) -> tuple[list[Pairs], list[str]]:
    """Return the documents of a mongoexport file in any of the three dialects, plus warnings.

    The warnings are for lines that do not parse (log format §2.7: report, do not crash).
    """
    docs, warnings = [], []
    with io.StringIO(_read(path).decode("utf-8", errors="replace"), newline=None) as f:
        for number, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                doc = json.loads(line, object_pairs_hook=_json_hook)
            except (ValueError, BSONError) as exc:  # bad JSON or a bad Extended JSON value ({"$oid": "zz"})
                warnings.append(f"{path}: line {number}: unreadable JSON ({type(exc).__name__}: {exc})")
                continue
            except RecursionError:
                warnings.append(f"{path}: line {number}: nested too deeply; ignored")
                continue
            if isinstance(doc, Pairs):
                docs.append(doc)
            else:
                warnings.append(f"{path}: line {number}: not a JSON object")
    return docs, warnings


#: mongodb_log's database and collection of designators (log format §2.7)
DESIGNATOR_DATABASE, DESIGNATOR_COLLECTION = "roslog", "logged_designators"
#: seconds to find a MongoDB server before the episode is given up
MONGODB_TIMEOUT = 5.0


@dataclass(frozen=True)
class MongoSource:
    """A live designator collection: a ``mongodb://`` URI, the collection, and how long to look for the server.

    The database is :data:`DESIGNATOR_DATABASE` unless the URI's path names
    one; the time is in seconds.
    """

    uri: str
    collection: str = DESIGNATOR_COLLECTION
    timeout: float = MONGODB_TIMEOUT

    def __str__(self) -> str:
        """Return the URI and the collection, as messages name the source."""
        return f"{self.uri} (collection {self.collection})"


def read_collection(collection: Any, ids: Iterable[str] | None = None) -> list[Pairs]:
    """Return the documents of a live ``logged_designators`` collection, decoded from the raw BSON.

    They are decoded exactly like a dump (log format §2.7 "Live MongoDB"); the
    server selects them by designator ID.
    """
    raw = collection.with_options(codec_options=CodecOptions(document_class=RawBSONDocument))
    query = {} if ids is None else {"designator._id": {"$in": sorted(set(ids))}}
    return [bson.decode(doc.raw, codec_options=CODEC_OPTIONS) for doc in raw.find(query)]


def query_mongodb(uri: str, timeout: float, default_database: str | None, fetch: Callable[[Any], T]) -> T:
    """Return ``fetch(database)`` on the database the ``mongodb://`` URI names (or ``default_database``).

    :class:`LogError` naming the server if the URI is unusable or names no
    database, no server answers within ``timeout`` seconds, it refuses the
    query or sends what is not BSON.
    """
    import pymongo
    from pymongo.errors import ConfigurationError, InvalidURI, PyMongoError
    from pymongo.uri_parser import parse_uri

    milliseconds = max(1, int(timeout * 1000))
    try:
        database = parse_uri(uri).get("database") or default_database
        if not database:
            raise LogError(uri, "MongoDB URI", "names no database: the NEEM's database, e.g. mongodb://host/neem_1")
        client: pymongo.MongoClient[dict[str, Any]]  # the default document class
        with pymongo.MongoClient(
            uri,
            serverSelectionTimeoutMS=milliseconds,
            connectTimeoutMS=milliseconds,
            socketTimeoutMS=10 * milliseconds,  # a server that stops answering mid-query
            appname="robot-memory",
        ) as client:
            return fetch(client[database])
    except LogError:
        raise
    except (InvalidURI, ConfigurationError, ValueError) as exc:
        raise LogError(uri, "MongoDB URI", f"not usable ({exc})") from exc
    except pymongo.errors.ServerSelectionTimeoutError as exc:
        raise LogError(uri, "MongoDB", f"no server answered within {timeout:g} s ({_first_line(exc)})") from exc
    except PyMongoError as exc:
        raise LogError(uri, "MongoDB", f"{type(exc).__name__}: {_first_line(exc)}") from exc
    except (BSONError, RecursionError) as exc:
        raise LogError(uri, "BSON data", f"a document is not readable ({type(exc).__name__}: {exc})") from exc


def read_mongodb(source: MongoSource | str, ids: Iterable[str] | None = None) -> list[Pairs]:
    """Return the documents from a live MongoDB (:func:`query_mongodb`).

    The database is :data:`DESIGNATOR_DATABASE` unless the URI names one.
    """
    if isinstance(source, str):
        source = MongoSource(source)
    collection = source.collection
    return query_mongodb(
        source.uri, source.timeout, DESIGNATOR_DATABASE, lambda database: read_collection(database[collection], ids)
    )


def _first_line(exc: Exception) -> str:
    """Return pymongo's message without the server's reply it appends (``, full error: ...``)."""
    text = str(exc).split(", full error:")[0].strip()
    return text.splitlines()[0] if text else type(exc).__name__


def collapsed_lists(doc: Pairs, where: str = "") -> list[str]:
    """Return the paths in ``doc`` of empty-key lists (log format §2.4) that look collapsed.

    Such a list looks collapsed when it is a ``""``-keyed document with one
    entry holding a document that is not itself such a list of two or more.
    That is what a list of
    ``{"": key, "": value}`` pairs turns into when the documents were decoded
    into dicts and stored again (every repeated ``""`` key but the last lost);
    a real log's pair documents always have both halves.

    >>> collapsed_lists(Pairs([("PARAMETERS", Pairs([("", Pairs([("", Pairs([("TYPE", "MUG")]))]))]))]))
    ['PARAMETERS', 'PARAMETERS/0']
    >>> collapsed_lists(Pairs([("PARAMETERS", Pairs([("", Pairs([("", "?OBJ"), ("", Pairs([("TYPE", "MUG")]))]))]))]))
    []
    """
    found = []
    stack = [(doc, where)]
    while stack:
        current, path = stack.pop()
        pairs = current.pairs
        if len(pairs) == 1 and pairs[0][0] == "" and isinstance(pairs[0][1], Pairs):
            inner = pairs[0][1].pairs
            if not (len(inner) >= 2 and all(k == "" for k, _ in inner)):
                found.append(path)
        for i, (key, value) in enumerate(pairs):
            if isinstance(value, Pairs):
                stack.append((value, f"{path}/{key or i}" if path else key or str(i)))
    return sorted(found)


def designator_id(doc: Pairs) -> str | None:
    """Return the join key ``designator._id`` of a document, or None (log format §3, Q19)."""
    body = doc.get("designator")
    if not isinstance(body, Pairs):
        return None
    ident = body.get("_id")
    return ident if isinstance(ident, str) else None


def index_documents(docs: Iterable[Pairs]) -> dict[str, list[Pairs]]:
    """Return the documents by ``designator._id``; duplicates are kept for the caller to judge (log format §3, Q2).

    Documents that are not designators are left out.
    """
    index: dict[str, list[Pairs]] = {}
    for doc in docs:
        ident = designator_id(doc)
        if ident is not None:
            index.setdefault(ident, []).append(doc)
    return index
