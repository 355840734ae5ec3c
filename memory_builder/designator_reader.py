"""Designator documents from a mongodump BSON file, mongoexport JSON lines or a
live MongoDB collection (log format §2.7), as ordered, duplicate-preserving
:class:`Pairs` documents, indexed by ``designator._id`` (log format §3).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator, MutableMapping
from pathlib import Path
from typing import Any

import bson
from bson import json_util
from bson.codec_options import CodecOptions
from bson.errors import BSONError
from bson.raw_bson import RawBSONDocument

from .errors import LogError


class Pairs(MutableMapping):
    """A document as an ordered list of ``(key, value)`` pairs; keys may repeat.

    ``__setitem__`` appends (so pymongo's decoder, which calls it once per
    element, keeps duplicates, log format §2.7); ``[key]`` gives the first value.
    """

    __slots__ = ("pairs",)

    def __init__(self, pairs: Iterable[tuple[str, Any]] = ()) -> None:
        self.pairs: list[tuple[str, Any]] = list(pairs)

    def __setitem__(self, key: str, value: Any) -> None:
        self.pairs.append((key, value))

    def __getitem__(self, key: str) -> Any:
        for k, v in self.pairs:
            if k == key:
                return v
        raise KeyError(key)

    def __delitem__(self, key: str) -> None:
        if key not in self:
            raise KeyError(key)
        self.pairs = [(k, v) for k, v in self.pairs if k != key]

    def __contains__(self, key: object) -> bool:
        return any(k == key for k, _ in self.pairs)

    def __iter__(self) -> Iterator[str]:
        return (k for k, _ in self.pairs)

    def __len__(self) -> int:
        return len(self.pairs)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Pairs) and self.pairs == other.pairs

    def __repr__(self) -> str:
        return f"Pairs({self.pairs!r})"

    def values_of(self, key: str) -> list[Any]:
        """All values stored under ``key``, in order."""
        return [v for k, v in self.pairs if k == key]


CODEC_OPTIONS = CodecOptions(document_class=Pairs, tz_aware=True)
_JSON_OPTIONS = json_util.JSONOptions(json_mode=json_util.JSONMode.RELAXED, document_class=Pairs, tz_aware=True)


def _json_hook(pairs: list[tuple[str, Any]]) -> Any:
    """Ordered pairs for plain objects, Extended JSON types for ``$`` objects."""
    if pairs and pairs[0][0].startswith("$"):
        return json_util.object_pairs_hook(pairs, _JSON_OPTIONS)
    return Pairs(pairs)


def read_bson(path: str | Path) -> list[Pairs]:
    """All documents of a mongodump ``.bson`` file (log format §2.7)."""
    try:
        with open(path, "rb") as f:
            return list(bson.decode_file_iter(f, codec_options=CODEC_OPTIONS))
    except (BSONError, ValueError, RecursionError) as exc:
        raise LogError(path, "BSON data", f"corrupt mongodump file ({type(exc).__name__}: {exc})") from exc


def read_json_lines(path: str | Path) -> tuple[list[Pairs], list[str]]:
    """Documents of a mongoexport file in any of the three dialects, plus
    warnings for lines that do not parse (log format §2.7: report, do not crash)."""
    docs, warnings = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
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


def read_collection(collection: Any, ids: Iterable[str] | None = None) -> list[Pairs]:
    """Documents of a live ``logged_designators`` collection, decoded from the
    raw BSON exactly like a dump (log format §2.7 "Live MongoDB")."""
    raw = collection.with_options(codec_options=CodecOptions(document_class=RawBSONDocument))
    query = {} if ids is None else {"designator._id": {"$in": sorted(set(ids))}}
    return [bson.decode(doc.raw, codec_options=CODEC_OPTIONS) for doc in raw.find(query)]


def read_mongodb(uri: str, ids: Iterable[str] | None = None, collection: str = "logged_designators") -> list[Pairs]:
    """Documents from a MongoDB URI ``mongodb://host[:port]/database`` (default
    database ``roslog``, mongodb_log's default)."""
    import pymongo
    from pymongo.uri_parser import parse_uri

    database = parse_uri(uri).get("database") or "roslog"
    client: pymongo.MongoClient[dict[str, Any]]  # the default document class
    with pymongo.MongoClient(uri) as client:
        return read_collection(client[database][collection], ids)


def designator_id(doc: Pairs) -> str | None:
    """The join key ``designator._id`` of a document, or None (log format §3, Q19)."""
    body = doc.get("designator")
    if not isinstance(body, Pairs):
        return None
    ident = body.get("_id")
    return ident if isinstance(ident, str) else None


def index_documents(docs: Iterable[Pairs]) -> dict[str, list[Pairs]]:
    """Documents by ``designator._id``; duplicates are kept for the caller to
    judge (log format §3, Q2).  Documents that are not designators are left out."""
    index: dict[str, list[Pairs]] = {}
    for doc in docs:
        ident = designator_id(doc)
        if ident is not None:
            index.setdefault(ident, []).append(doc)
    return index
