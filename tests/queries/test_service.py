"""The query service: a real ``robot-memory serve`` (uvicorn on a
loopback port) driven by the thin client, concurrent clients and plain HTTP,
while ``robot-memory learn`` adds to the memory it serves."""

from __future__ import annotations

import http.client
import json
import subprocess
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from memory_builder import learn, storage
from memory_builder.log_writer import Goal
from queries import RobotMemory, json_api
from queries.client import MemoryClient, ServiceError
from queries.live_memory import LiveMemory
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience, write_episode
from tests.helpers.service import SCRIPT, running_service

TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
MUG = "(an object (type mug))"
MUG_ON_CUPBOARD = '(an object (type mug) (at (a location (on "Cupboard"))))'


def pick(kind: str, on: str, failure: str | None = None) -> Goal:
    return experience([["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": obj(kind, on, extra=" (color red)")}, failure=failure)


#: Episodes that change the answers: each shifts P(success) of a mug and what is on the cupboard.
EPISODES = [
    [pick("mug", "Cupboard"), pick("mug", "Cupboard", NOT_FOUND), pick("plate", "Cupboard")],
    [pick("mug", "Cupboard"), pick("mug", "CounterTop")],
    [pick("plate", "Cupboard", NOT_FOUND), pick("bowl", "Cupboard"), pick("mug", "Cupboard", NOT_FOUND)],
    [pick("mug", "CounterTop"), pick("bowl", "CounterTop")],
    [pick("cup", "Cupboard"), pick("mug", "Cupboard")],
]


#: The questions asked: label -> (function of json_api and of the client, arguments).
QUESTIONS = {
    "success": ("success", TASK, GOAL, {"?OBJ": MUG}),
    "expect": ("expect", '(a location (on "Cupboard"))', TASK, GOAL),
    "expect-taskless": ("expect", '(a location (on "Cupboard"))'),
    "query": ("query", ["failure(Task,?f)"], TASK, GOAL, {"?OBJ": MUG_ON_CUPBOARD}),
    "complete": ("complete", "?OBJ", MUG, TASK, GOAL, 4),
}


def in_process(directory: Path) -> dict:
    memory = RobotMemory(directory)
    return {label: getattr(json_api, name)(memory, *args) for label, (name, *args) in QUESTIONS.items()}


def through(client: MemoryClient) -> dict:
    return {label: getattr(client, name)(*args) for label, (name, *args) in QUESTIONS.items()}


def same(a, b) -> bool:
    """JSON answers equal, probabilities to 1e-9."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return abs(a - b) <= 1e-9
    return a == b


@contextmanager
def serving(directory: Path, *extra: str):
    """``robot-memory serve`` on a free loopback port; yields (client, url, process)."""
    with running_service(directory, "--poll", "0.05", *extra) as service:
        assert " on http://127.0.0.1:" in service.line, service.line
        yield MemoryClient(service.url), service.url, service.process
    assert service.process.returncode == 0, service.stderr  # SIGTERM is a normal end (uvicorn itself re-raises it)
    assert "Traceback" not in service.stderr, service.stderr


def episode_dirs(tmp_path: Path) -> list[Path]:
    return [write_episode(tmp_path / f"episode-{i}", goals, seed=i) for i, goals in enumerate(EPISODES)]


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    """One service for the tests that only ask it (none learns into its memory);
    it must still exit with 0 after all of them."""
    folder = tmp_path_factory.mktemp("served")
    episodes = episode_dirs(folder)
    learn(episodes[:2], folder / "memory")
    with serving(folder / "memory") as (client, url, process):
        yield folder / "memory", client, url


def test_answers_equal_the_cli_and_the_library(served):
    directory, client, _ = served
    expected = in_process(directory)
    assert same(through(client), expected)
    assert expected["success"]["experience"] and 0 < expected["success"]["success"] < 1
    cli = subprocess.run(
        [str(SCRIPT), "success", "--memory", str(directory), "--task", TASK, "--goal", GOAL]
        + ["--parameter", f"?OBJ={MUG}", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert same(json.loads(cli.stdout), client.success(TASK, GOAL, {"?OBJ": MUG}))
    info = client.info()
    assert info["generation"] == storage.generation(directory).name and info["episodes"] == 2


def test_a_completion_session_gives_the_next_candidate_after_a_failed_attempt(served):
    directory, client, url = served
    expected = json_api.complete(RobotMemory(directory), "?OBJ", MUG, TASK, GOAL, 10)["candidates"]
    assert len(expected) >= 2
    tried = []
    for candidate in client.completions("?OBJ", MUG, TASK, GOAL):
        tried.append(candidate)  # the attempt failed: ask for the next
    assert same(tried, expected)
    # the session ended with the loop: asking it again is a clear 404
    first = client.request("POST", "/completions", {"parameter": "?OBJ", "designator": MUG, "task": TASK, "goal": GOAL})
    assert first["produced"] == 1 and same(first["candidate"], expected[0])
    client.request("DELETE", f"/completions/{first['session']}")
    with pytest.raises(ServiceError) as error:
        client.request("POST", f"/completions/{first['session']}/next")
    assert error.value.status == 404 and "no completion session" in error.value.message


BAD_REQUESTS = [
    ("POST", "/success", {"task": TASK}, 422, "goal: Field required"),
    ("POST", "/success", {"task": TASK, "goal": GOAL, "colour": "red"}, 422, "colour: Extra inputs"),
    ("POST", "/success", {"task": 3, "goal": GOAL}, 422, "task: Input should be a valid string"),
    ("POST", "/success", {"task": TASK, "goal": GOAL, "parameters": {"?OBJ": "(an object (type"}}, 400, "unclosed"),
    ("POST", "/success", {"task": TASK, "goal": GOAL, "parameters": {"": MUG}}, 400, "needs a key"),
    ("POST", "/query", {"queries": ["noSuchPredicate(Task,?x)"], "task": TASK, "goal": GOAL}, 400, "undefined"),
    ("POST", "/query", {"queries": ["failure(Task,?f"], "task": TASK, "goal": GOAL}, 400, "cannot read the query"),
    ("POST", "/query", {"queries": ["failure(Nobody,?f)"], "task": TASK, "goal": GOAL}, 400, "constants"),
    ("POST", "/query", {"queries": ["failure"], "evidence": ["name(Task,"]}, 400, "evidence atom"),
    ("POST", "/query", {"queries": []}, 422, "queries: List should have at least 1 item"),
    ("POST", "/complete", {"parameter": "?OBJ", "designator": MUG, "count": -1}, 422, "count"),
    ("POST", "/complete", {"parameter": "", "designator": MUG}, 400, "goal parameter's key"),
    ("POST", "/expect", {"location": "(a location (on x)", "task": TASK}, 400, "unclosed"),
    ("POST", "/expect", {"location": "(a location)", "task": TASK}, 400, "needs its goal pattern"),
    ("POST", "/completions/nope/next", None, 404, "no completion session"),
    ("GET", "/no-such-thing", None, 404, "Not Found"),
    ("GET", "/success", None, 405, "Method Not Allowed"),
]


def test_bad_requests_get_a_json_error_naming_the_problem(served):
    _, client, url = served
    for method, path, body, status, message in BAD_REQUESTS:
        with pytest.raises(ServiceError) as error:
            client.request(method, path, body)
        assert (error.value.status, message in error.value.message) == (status, True), (path, body, error.value)
    assert client.info()["episodes"] == 2  # still serving


def _raw(url: str, method: str, path: str, body: bytes, headers: dict) -> tuple[int, dict]:
    host, port = url.removeprefix("http://").split(":")
    connection = http.client.HTTPConnection(host, int(port), timeout=30)
    connection.request(method, path, body=body, headers=headers)
    response = connection.getresponse()
    return response.status, json.loads(response.read())


@pytest.mark.parametrize(
    "body, headers, status, message",
    [
        (b"{not json", {"Content-Type": "application/json"}, 422, "JSON decode error"),
        (b'["a list"]', {"Content-Type": "application/json"}, 422, "valid dictionary"),
        (b"\xff\xfe", {"Content-Type": "application/json"}, 422, "bad request"),
        (b"x" * 1_000_001, {"Content-Type": "application/json"}, 413, "over the limit"),
    ],
)
def test_malformed_bodies_are_refused_and_the_service_goes_on(served, body, headers, status, message):
    _, client, url = served
    got, answer = _raw(url, "POST", "/success", body, headers)
    assert got == status and message in answer["error"], answer
    assert client.success(TASK, GOAL, {"?OBJ": MUG})["experience"]


def test_openapi_schema_lists_every_question(served):
    _, client, _ = served
    schema = client.request("GET", "/openapi.json")
    assert {"/success", "/expect", "/query", "/complete", "/completions", "/completions/{session}/next"} <= set(
        schema["paths"]
    )
    answer = schema["components"]["schemas"]["SuccessAnswer"]["properties"]
    assert set(answer) == {"experience", "success", "failures"}


def _generations_seen(asked: list[tuple[str, dict]], expected: list[dict]) -> list[int]:
    """The memory (index into ``expected``) each answer is of, never going back:
    an answer of no whole memory, or of an older one than the client saw
    before, fails the test.  (The five questions of one round may straddle a
    swap; each request is answered by one memory.)"""
    seen, current = [], 0
    for name, answer in asked:
        later = [k for k in range(current, len(expected)) if same(answer, expected[k][name])]
        assert later, f"{name}: {answer} is the answer of no memory from the {current + 1}th on"
        current = later[0]
        seen.append(current)
    return seen


@pytest.mark.slow
def test_learning_while_serving(tmp_path):
    """Eight clients ask while four ``robot-memory learn`` runs add episodes: no
    request fails, every answer is that of one whole memory (before or after a
    save, never older than one a client saw), and after the last save the
    answers are a fresh memory's."""
    episodes = episode_dirs(tmp_path)
    expected = []  # the answers of the memory after 1, 2, ... episodes, each opened fresh
    for k in range(1, len(episodes) + 1):
        learn(episodes[:k], tmp_path / f"reference-{k}")
        expected.append(in_process(tmp_path / f"reference-{k}"))
    assert all(not same(a["success"], b["success"]) for a, b in zip(expected, expected[1:]))  # saves change answers
    learn(episodes[:1], tmp_path / "memory")
    with serving(tmp_path / "memory") as (client, _, _):
        stop, errors = threading.Event(), []
        asked: list[list[tuple[str, dict]]] = [[] for _ in range(8)]

        def ask(mine: list) -> None:
            own = MemoryClient(client.url)
            while not stop.is_set():
                try:
                    mine.extend(through(own).items())
                except Exception as exc:  # noqa: BLE001 -- any failure is what the test looks for
                    errors.append(exc)

        # daemon threads, stopped however the block ends: a failed learn must not leave them asking forever
        clients = [threading.Thread(target=ask, args=(mine,), daemon=True) for mine in asked]
        for thread in clients:
            thread.start()
        try:
            for episode in episodes[1:]:
                done = subprocess.run(
                    [str(SCRIPT), "learn", str(episode), "--memory", str(tmp_path / "memory")],
                    capture_output=True,
                    text=True,
                    timeout=300,
                )
                assert done.returncode == 0, done.stderr
                time.sleep(0.5)
            deadline = time.monotonic() + 60
            while client.info()["episodes"] != len(episodes) and time.monotonic() < deadline:
                time.sleep(0.05)
            time.sleep(0.3)
        finally:
            stop.set()
            for thread in clients:
                thread.join()
        assert errors == []
        assert all(len(mine) > 10 for mine in asked)
        seen = {k for mine in asked for k in _generations_seen(mine, expected)}
        assert len(seen) >= 3  # the clients saw the memory grow
        info = client.info()
        assert info["episodes"] == len(episodes) and info["reloads"] == len(episodes) - 1
        assert same(through(client), expected[-1])
        assert same(through(client), in_process(tmp_path / "memory"))


def test_a_generation_that_cannot_be_opened_leaves_the_memory_answering(tmp_path, caplog):
    episodes = episode_dirs(tmp_path)
    learn(episodes[:1], tmp_path / "memory")
    live = LiveMemory(tmp_path / "memory", poll=0.05)
    before = live.memory
    files = sorted(live.loaded.generation.iterdir(), key=lambda p: p.name == "memory.json")  # the manifest last
    good = {p.name: p.read_bytes() for p in files}
    assert live.check() is False  # nothing new
    with storage.lock(tmp_path / "memory"):
        storage.write_generation(tmp_path / "memory", {"memory.json": b"{ not json"})
    assert live.check() is False and live.memory is before
    assert live.failed is not None and "memory.json" in live.failed[1]
    assert "previous one keeps answering" in caplog.text
    with storage.lock(tmp_path / "memory"):  # repaired: a good generation after the bad one is picked up
        storage.write_generation(tmp_path / "memory", good)
    learn(episodes[:2], tmp_path / "memory")
    assert live.check() is True and live.memory is not before and live.memory.episode_count == 2


@pytest.mark.slow
def test_serve_binds_loopback_by_default_and_reports_a_busy_port(tmp_path):
    learn(episode_dirs(tmp_path)[:1], tmp_path / "memory")
    with serving(tmp_path / "memory") as (client, url, _):
        assert url.startswith("http://127.0.0.1:")
        port = url.rsplit(":", 1)[1]
        busy = subprocess.run(
            [str(SCRIPT), "serve", "--memory", str(tmp_path / "memory"), "--port", port],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert busy.returncode == 2 and f"cannot listen on 127.0.0.1:{port}" in busy.stderr
    missing = subprocess.run(
        [str(SCRIPT), "serve", "--memory", str(tmp_path / "nothing")], capture_output=True, text=True, timeout=120
    )
    assert missing.returncode == 2 and "not a robot memory" in missing.stderr


def test_an_unexpected_failure_is_a_json_500_and_the_service_goes_on(tmp_path, monkeypatch, caplog):
    """A bug behind a question (here a failing json_api.success) answers 500
    with the error's JSON shape and a logged traceback; the next request is
    answered.  In process, so that the bug can be planted."""
    import uvicorn

    from queries import service

    learn(episode_dirs(tmp_path)[:1], tmp_path / "memory")
    expected = in_process(tmp_path / "memory")["success"]
    original, failures = json_api.success, [RuntimeError("planted")]

    def success(*args):
        if failures:
            raise failures.pop()
        return original(*args)

    monkeypatch.setattr(json_api, "success", success)
    live = LiveMemory(tmp_path / "memory", poll=0.05)
    sock = service._bind("127.0.0.1", 0)
    server = uvicorn.Server(uvicorn.Config(service.create_app(live), log_level="warning", access_log=False))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    try:
        client = MemoryClient(f"http://127.0.0.1:{sock.getsockname()[1]}")
        deadline = time.monotonic() + 30
        while not server.started and time.monotonic() < deadline:
            time.sleep(0.01)
        with pytest.raises(ServiceError) as error:
            client.success(TASK, GOAL, {"?OBJ": MUG})
        assert error.value.status == 500
        assert error.value.message.startswith("internal error (RuntimeError: planted); the service goes on")
        assert same(client.success(TASK, GOAL, {"?OBJ": MUG}), expected)
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        sock.close()
    assert "POST /success failed" in caplog.text and "RuntimeError: planted" in caplog.text


def test_the_client_reports_a_service_that_is_not_there():
    with pytest.raises(ServiceError) as error:
        MemoryClient("http://127.0.0.1:9", timeout=5).info()  # the discard port: nobody listens
    assert error.value.status is None
    with pytest.raises(ValueError, match="http://127.0.0.1:8765"):
        MemoryClient("ftp://example")


def test_the_listening_socket_names_tcp_so_answers_are_not_held_back():
    """asyncio sets TCP_NODELAY only on connections of a socket whose protocol is
    IPPROTO_TCP; without it every answer on a kept-alive connection waited 40 ms
    (Nagle's algorithm against the client's delayed ACK)."""
    import socket

    from queries.service import _bind

    sock = _bind("127.0.0.1", 0)
    try:
        assert sock.proto == socket.IPPROTO_TCP and sock.getsockname()[0] == "127.0.0.1"
    finally:
        sock.close()
