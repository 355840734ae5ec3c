"""Designators from a live MongoDB, against a MongoDB
wire-protocol server on a loopback port: mockupdb, driven by the real pymongo
client (no ``mongod`` exists in the package registries here; docs/fleet.md).
The server side of each test is the test's: it answers ``find`` by applying
the ``$in`` filter pymongo sent to the documents of a mongodump file."""

from __future__ import annotations

import shutil
import socket
import warnings
from pathlib import Path

import bson
import pytest
from bson.codec_options import CodecOptions
from bson.raw_bson import RawBSONDocument
from mockupdb import MockupDB, OpMsg

from memory_builder import Memory, learn
from robot_memory_cli.main import main
from tests.helpers.log_samples import generated_episode, snapshot

COLLECTION = "logged_designators"


class Server:
    """A wire-protocol server holding designator documents (raw BSON, so
    repeated keys survive as in a real collection) and the filters it was asked."""

    def __init__(self, documents: list[RawBSONDocument], refuse: bool = False) -> None:
        self.documents, self.filters = documents, []
        # mockupdb listens on localhost only
        self.mock = MockupDB(auto_ismaster={"ismaster": True, "minWireVersion": 0, "maxWireVersion": 21})
        self.mock.autoresponds("endSessions")
        self.mock.autoresponds(OpMsg("find", COLLECTION), self.refuse if refuse else self.find)
        self.mock.run()

    @property
    def uri(self) -> str:
        return f"mongodb://{self.mock.address_string}/roslog"

    def find(self, request) -> bool:
        query = request["filter"]
        self.filters.append(query)
        wanted = set(query["designator._id"]["$in"])
        chosen = [d for d in self.documents if d["designator"]["_id"] in wanted]
        return request.replies({"cursor": {"id": 0, "ns": f"roslog.{COLLECTION}", "firstBatch": chosen}})

    @staticmethod
    def refuse(request) -> bool:
        return request.command_err(code=13, errmsg="not authorized on roslog to execute command find")


def _raw(path: Path) -> list[RawBSONDocument]:
    return list(bson.decode_file_iter(path.open("rb"), codec_options=CodecOptions(document_class=RawBSONDocument)))


@pytest.fixture
def fleet(tmp_path):
    """Two episodes with dumps (the reference), the same OWL files without
    them, and all their documents in one collection."""
    with_files, documents = [], []
    for i, obj in enumerate(["MUG", "PLATE"]):
        owl = generated_episode(i, obj=obj, fail=i == 1).write(tmp_path / "files" / f"ep{i}")
        with_files.append(owl)
        documents += _raw(owl.parent / "logged_designators.bson")
    bare = []
    for owl in with_files:
        target = tmp_path / "bare" / owl.parent.name
        target.mkdir(parents=True)
        shutil.copy(owl, target / owl.name)
        bare.append(target / owl.name)
    return with_files, bare, documents


def test_designators_from_the_server_learn_what_the_dumps_learn(fleet, tmp_path):
    with_files, bare, documents = fleet
    learn(with_files, tmp_path / "reference")
    other = generated_episode(7, obj="CUP").write(tmp_path / "other" / "ep7")
    server = Server(documents + _raw(other.parent / "logged_designators.bson"))  # also another episode's
    try:
        summary = learn(bare, tmp_path / "memory", mongodb=server.uri)
    finally:
        server.mock.stop()
    assert summary.failed == [] and summary.unresolved_designators == 0
    learned, reference = snapshot(tmp_path / "memory"), snapshot(tmp_path / "reference")
    # the same memory: only the episodes' recorded source (where the OWL file was) differs
    learned["memory.json"] = learned["memory.json"].replace(b"/bare/", b"/files/")
    assert learned == reference
    # the server selected by ID: one query per episode, for designators of that episode only
    asked = [set(f["designator._id"]["$in"]) for f in server.filters]
    dumped = [{d["designator"]["_id"] for d in _raw(owl.parent / "logged_designators.bson")} for owl in with_files]
    assert len(asked) == len(bare) and all(ids and ids <= own for ids, own in zip(asked, dumped))
    # the goal designator's repeated "" keys survived: the ?OBJ parameter was learned
    assert {f.parameter for f in Memory.open(tmp_path / "memory").task_counts} >= {"?OBJ"}


def test_a_collection_loaded_into_dicts_is_noticed(fleet, tmp_path):
    """A dump decoded the ordinary way (dicts) and stored again has lost its
    repeated keys: the reader warns, naming the designator."""
    _, bare, documents = fleet
    collapsed = [RawBSONDocument(bson.encode(bson.decode(d.raw))) for d in documents]
    server = Server(collapsed)
    try:
        summary = learn(bare, tmp_path / "memory", mongodb=server.uri)
    finally:
        server.mock.stop()
    found = [w for w in summary.warnings if "look like collapsed lists" in w]
    assert found and all(server.uri in w and "mongorestore" in w for w in found)
    assert "?OBJ" not in {f.parameter for f in Memory.open(tmp_path / "memory").task_counts}


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_unreachable_server_is_one_clear_error_per_episode(fleet, tmp_path):
    with_files, bare, _ = fleet
    uri = f"mongodb://127.0.0.1:{_closed_port()}/roslog"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = learn(bare, tmp_path / "memory", mongodb=uri, mongodb_timeout=0.3)
    assert [episode for episode, _ in summary.failed] == [str(p) for p in bare]
    assert all(uri in problem and "no server answered within 0.3 s" in problem for _, problem in summary.failed)
    assert summary.learned == []


def test_a_refusing_server_is_one_clear_error_per_episode(fleet, tmp_path, capsys):
    _, bare, documents = fleet
    server = Server(documents, refuse=True)
    try:
        code = main(["learn", *map(str, bare), "--memory", str(tmp_path / "m"), "--mongodb", server.uri])
    finally:
        server.mock.stop()
    err = capsys.readouterr().err
    assert code == 1 and err.count("not authorized on roslog") == len(bare) and "Traceback" not in err


def test_a_bad_uri_is_a_clear_error(fleet, tmp_path):
    _, bare, _ = fleet
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        summary = learn(bare[:1], tmp_path / "memory", mongodb="mongodb://127.0.0.1:99999/roslog")
    assert len(summary.failed) == 1 and "MongoDB URI: not usable" in summary.failed[0][1]
