"""A NEEM's triples, from any of the forms it comes in (docs/log-format.md, "NEEMs").

A NEEM (narrative-enabled episodic memory) is one episode as RDF triples.
CRAM's ``cram_cloud_logger`` (2018-2019) wrote it as an RDF/XML file; KnowRob 2
keeps it in MongoDB, one document per triple in the collection ``triples``,
which ``mongodump`` writes as ``triples.bson`` and openEASE exports as
JSON-LD.  Every form becomes the same :class:`NeemTriples`: a list of
``(subject, predicate, object)`` texts, so that what is learned does not
depend on the form:

* IRIs are kept whole, except those a parser made absolute from a *relative*
  reference (``BOWL-1``, ``(:BOTTOM :TOP)``, written by the logger as plain
  text): a ``file:`` IRI under the file's own folder, or any other ``file:``
  IRI, is the text after its last ``/`` -- what the logger wrote;
* a literal is its lexical text (a number from BSON is its ``repr``).

Each form is read within the existing bounds: regular files of at most
:data:`~memory_builder.xml_guard.MAX_OWL_BYTES` bytes; RDF/XML through the
hardened reader of :mod:`owl_reader`; JSON-LD without any ``@context`` that
would be fetched from elsewhere; BSON with pymongo's ``bson`` (a dump cut short
is refused).  A triple whose time scope is empty (``since`` after ``until``)
is refused: it was never true.

    >>> written("file:///logs/ep1/BOWL-1", "file:///logs/ep1/")
    'BOWL-1'
    >>> written("http://knowrob.org/kb/knowrob.owl#Reaching_X", "file:///logs/ep1/")
    'http://knowrob.org/kb/knowrob.owl#Reaching_X'
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import unquote

import bson
from bson.errors import BSONError
from rdflib import Graph, URIRef
from rdflib.parser import create_input_source

from .designator_reader import query_mongodb
from .errors import LogError
from .owl_reader import episode_bytes, quiet_rdflib

#: rdflib's formats of the NEEM files read here (an RDF/XML ``.owl`` NEEM is read by
#: :mod:`owl_reader`, which parses semrec logs too, and told apart by :mod:`memory_builder.learning`)
RDF_FORMATS = {".jsonld": "json-ld", ".ttl": "turtle"}
#: the file of a ``mongodump`` of KnowRob 2's triples collection
TRIPLES_DUMP = "triples.bson"
NEEM_COLLECTION = "triples"


@dataclass(frozen=True)
class NeemCollection:
    """A live KnowRob 2 ``triples`` collection.

    It is given by a ``mongodb://`` URI naming the NEEM's database, the
    collection, and how long to look for the server.
    """

    uri: str
    collection: str = NEEM_COLLECTION
    timeout: float = 5.0

    def __str__(self) -> str:
        """Return the URI and the collection, as messages name the source."""
        return f"{self.uri} (collection {self.collection})"


@dataclass
class NeemTriples:
    """One NEEM as text triples (module docstring)."""

    source: str
    triples: list[tuple[str, str, str]]


def written(iri: str, base: str) -> str:
    """Return what the logger wrote for an IRI a parser resolved against ``base`` (module docstring)."""
    if iri.startswith(base):
        return unquote(iri[len(base) :])
    if iri.startswith("file:"):
        return unquote(iri.rsplit("/", 1)[-1])
    return iri


def _text(term: Any, base: str) -> str:
    return written(str(term), base) if isinstance(term, URIRef) else str(term)


def from_graph(source: str, graph: Iterable[tuple], base: str) -> NeemTriples:
    """Return the text triples of parsed rdflib triples (blank nodes keep their rdflib ids)."""
    return NeemTriples(source, [(_text(s, base), _text(p, base), _text(o, base)) for s, p, o in graph])


def _remote_contexts(node: Any) -> Iterator[str]:
    """Every ``@context`` or ``@import`` in a JSON-LD document that names another document."""
    stack = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            for key, value in item.items():
                if key in ("@context", "@import"):
                    values = value if isinstance(value, list) else [value]
                    yield from (v for v in values if isinstance(v, str))
                stack.append(value)
        elif isinstance(item, list):
            stack.extend(item)


def base_of(path: Path) -> str:
    """Return the base IRI a parser resolves the file's relative references against: its folder."""
    return path.absolute().parent.as_uri() + "/"


def read_rdf_file(path: str | Path) -> NeemTriples:
    """Read a NEEM file in JSON-LD (``.jsonld``) or Turtle (``.ttl``).

    RDF/XML is read by :func:`memory_builder.owl_reader.read_owl` and passed to
    :func:`from_graph`.
    """
    path = Path(path)
    form = RDF_FORMATS.get(path.suffix.lower())
    if form is None:
        raise LogError(path, "file", "not a JSON-LD (.jsonld) or Turtle (.ttl) NEEM")
    data = episode_bytes(path)
    what = "JSON-LD" if form == "json-ld" else "Turtle"
    if form == "json-ld":
        try:
            document = json.loads(data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise LogError(path, "JSON-LD", f"not readable JSON ({exc})") from exc
        remote = next(_remote_contexts(document), None)
        if remote is not None:
            raise LogError(
                path, "JSON-LD @context", f"names another document ({remote[:80]!r}), which would be fetched; refused"
            )
        del document
    graph = Graph()
    try:
        with quiet_rdflib():
            graph.parse(
                source=create_input_source(data=data, format=form, publicID=path.absolute().as_uri()), format=form
            )
    except LogError:
        raise
    except Exception as exc:  # rdflib's parsers raise many kinds
        raise LogError(path, what, f"not a readable {what} file ({type(exc).__name__}: {str(exc)[:200]})") from exc
    return from_graph(str(path), graph, base_of(path))


def _object_text(value: Any) -> str | None:
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return repr(value)
    return None


def _scope_is_empty(scope: Any) -> bool:
    time = scope.get("time") if isinstance(scope, dict) else None
    if not isinstance(time, dict):
        return False
    since, until = time.get("since"), time.get("until")
    if isinstance(since, bool) or isinstance(until, bool):
        return False
    return isinstance(since, (int, float)) and isinstance(until, (int, float)) and since > until


def triples_of_documents(documents: Iterable[Any], where: str) -> NeemTriples:
    """Return KnowRob 2 triple documents as text triples.

    The documents have ``s``, ``p``, ``o``, ``scope`` (``o*``, ``p*`` and
    ``graph`` are not needed); :class:`LogError` for a document that is not one,
    or whose time scope is empty.
    """
    triples = []
    for number, doc in enumerate(documents, 1):
        if not isinstance(doc, dict):
            raise LogError(where, f"document {number}", "not a document")
        s, p, o = doc.get("s"), doc.get("p"), _object_text(doc.get("o"))
        if not isinstance(s, str) or not isinstance(p, str) or o is None:
            raise LogError(where, f"document {number}", "not a triple: needs text fields s and p and a value o")
        if _scope_is_empty(doc.get("scope")):
            time = doc["scope"]["time"]
            raise LogError(
                where,
                f"document {number} ({s} {p})",
                f"its time scope is empty (since {time['since']!r} is after until {time['until']!r}); refused",
            )
        triples.append((s, p, o))
    return NeemTriples(where, triples)


def read_triples_dump(path: str | Path) -> NeemTriples:
    """Read a mongodump ``triples.bson`` (no server needed)."""
    path = Path(path)
    data = episode_bytes(path)
    try:
        documents = list(bson.decode_iter(data))
    except (BSONError, ValueError, RecursionError) as exc:
        raise LogError(path, "BSON data", f"not a whole mongodump ({type(exc).__name__}: {exc}); refused") from exc
    return triples_of_documents(documents, str(path))


def read_triples_collection(source: NeemCollection) -> NeemTriples:
    """Read a live KnowRob 2 triples collection (the database named by the URI; :func:`query_mongodb`)."""
    wanted = {"_id": 0, "s": 1, "p": 1, "o": 1, "scope": 1}
    documents = query_mongodb(
        source.uri, source.timeout, None, lambda database: list(database[source.collection].find({}, wanted))
    )
    return triples_of_documents(documents, str(source))


def is_neem_file(path: Path) -> bool:
    """Return whether a file can only be a NEEM (``.owl`` files are told apart after parsing)."""
    return path.name == TRIPLES_DUMP or path.suffix.lower() in RDF_FORMATS


def read_neem_file(path: str | Path) -> NeemTriples:
    """Read the triples of a NEEM file that is not RDF/XML."""
    path = Path(path)
    return read_triples_dump(path) if path.name == TRIPLES_DUMP else read_rdf_file(path)
