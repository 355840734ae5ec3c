"""``robot-memory serve --workers N`` (queries.workers): every worker answers from
one generation, sessions go on across workers, a dead worker comes back, and
SIGTERM ends the service with status 0."""

from __future__ import annotations

import http.client
import json
import os
import signal
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from memory_builder import learn
from queries.workers import owner_of, session_prefix
from tests.helpers.designators import obj
from tests.helpers.query_episodes import experience, write_episode
from tests.helpers.service import running_service

TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
WORKERS = 2


def _episode(folder: Path, kinds: list[str], seed: int) -> Path:
    pattern = [["OBJECT-IN-HAND", "?OBJ"]]
    goals = [experience(pattern, {"?OBJ": obj(k, on)}) for k in kinds for on in ("Cupboard", "CounterTop")]
    return write_episode(folder, goals, seed)


class Service:
    """A running ``robot-memory serve`` and plain HTTP to it, a new connection per request."""

    def __init__(self, process: subprocess.Popen, host: str, port: int) -> None:
        self.process, self.host, self.port = process, host, port

    def call(self, method: str, path: str, body: dict | None = None) -> tuple[int, int, object]:
        """(status, the worker that received the request, the JSON answer)."""
        connection = http.client.HTTPConnection(self.host, self.port, timeout=60)
        try:
            data = None if body is None else json.dumps(body)
            connection.request(method, path, body=data, headers={"Content-Type": "application/json"})
            response = connection.getresponse()
            raw = response.read()
            return response.status, int(response.getheader("x-robot-memory-worker")), json.loads(raw) if raw else None
        finally:
            connection.close()

    def until(self, predicate, tries: int = 400) -> list:
        """Ask ``GET /memory`` until ``predicate`` holds of the answers so far (new connections spread them)."""
        answers = []
        for _ in range(tries):
            answers.append(self.call("GET", "/memory"))
            if predicate(answers):
                return answers
            time.sleep(0.01)
        raise AssertionError(f"never held over {tries} answers: {answers[-5:]}")


@contextmanager
def serving(directory: Path) -> Iterator[Service]:
    with running_service(directory, "--poll", "0.05", "--workers", str(WORKERS)) as running:
        assert f"with {WORKERS} worker(s)" in running.line, running.line
        yield Service(running.process, *running.host_and_port)


@pytest.fixture
def memory(tmp_path) -> Path:
    learn([_episode(tmp_path / "e0", ["mug", "plate"], 0)], tmp_path / "memory")
    return tmp_path / "memory"


def _workers_seen(answers) -> set[int]:
    return {worker for _, worker, _ in answers}


@pytest.mark.slow
def test_every_worker_answers_from_one_generation_and_reloads(memory, tmp_path):
    with serving(memory) as service:
        answers = service.until(lambda a: _workers_seen(a) == set(range(WORKERS)))
        assert {body["worker"] for _, _, body in answers} == set(range(WORKERS))  # the header names who answered
        assert len({body["pid"] for _, _, body in answers}) == WORKERS
        first = {body["generation"] for _, _, body in answers}
        assert len(first) == 1
        learn([_episode(tmp_path / "e1", ["bowl"], 1)], memory)
        # every worker reloads on its own; each answer names the one generation it came from
        after = service.until(lambda a: {w for _, w, b in a if b["generation"] not in first} == set(range(WORKERS)))
        newest = {b["generation"] for _, _, b in after if b["generation"] not in first}
        assert len(newest) == 1 and all(b["generation"] in first | newest for _, _, b in after)


@pytest.mark.slow
def test_a_session_goes_on_whichever_worker_is_asked(memory):
    question = {"parameter": "?OBJ", "designator": "(an object (type mug))", "task": TASK, "goal": GOAL}
    with serving(memory) as service:
        status, owner, first = service.call("POST", "/completions", question)
        assert status == 200 and first["candidate"] is not None
        session = first["session"]
        assert owner_of(session) == owner and session.startswith(session_prefix(owner))
        answers = []
        for _ in range(200):  # until a request reached another worker than the session's and one its own
            answers.append(service.call("POST", f"/completions/{session}/next"))
            if {w for _, w, _ in answers} == set(range(WORKERS)):
                break
        assert {w for _, w, _ in answers} == set(range(WORKERS))
        assert all(status == 200 for status, _, _ in answers)
        produced = [body["produced"] for _, _, body in answers]
        assert produced == sorted(produced) and produced[-1] >= first["produced"]
        others = [(s, w, b) for s, w, b in answers if w != owner]
        assert others and all(b["session"] == session for _, _, b in others)
        status, _, _ = service.call("DELETE", f"/completions/{session}")
        assert status == 204
        assert service.call("POST", f"/completions/{session}/next")[0] == 404
        assert service.call("DELETE", f"/completions/{session}")[0] == 404
        # an id naming another worker, with characters a path must escape: a clear 404 wherever it lands
        for _ in range(20):
            assert service.call("POST", f"/completions/{session_prefix(1 - owner)}a%20b%2Fc/next")[0] == 404


@pytest.mark.slow
def test_a_dead_worker_is_started_again_and_sigterm_ends_all_with_status_0(memory):
    with serving(memory) as service:
        answers = service.until(lambda a: _workers_seen(a) == set(range(WORKERS)))
        pids = {body["worker"]: body["pid"] for _, _, body in answers}
        os.kill(pids[0], signal.SIGKILL)
        again = service.until(lambda a: any(b["worker"] == 0 and b["pid"] != pids[0] for _, _, b in a))
        pids[0] = next(b["pid"] for _, _, b in again if b["worker"] == 0 and b["pid"] != pids[0])
        started = time.monotonic()
        service.process.send_signal(signal.SIGTERM)
        _, stderr = service.process.communicate(timeout=60)
        assert service.process.returncode == 0, stderr
        assert time.monotonic() - started < 10
        assert "Traceback" not in stderr
        for pid in pids.values():
            with pytest.raises(ProcessLookupError):
                os.kill(pid, 0)


def test_session_ids_name_their_worker():
    assert owner_of(session_prefix(3) + "abc_-9") == 3
    assert owner_of("abc") is None and owner_of("x1.abc") is None and owner_of("w.abc") is None


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


@pytest.mark.slow
def test_no_worker_outlives_a_killed_service(memory):
    with serving(memory) as service:
        answers = service.until(lambda a: _workers_seen(a) == set(range(WORKERS)))
        pids = {body["pid"] for _, _, body in answers}
        service.process.kill()  # SIGKILL: the parent cannot pass anything on
        deadline = time.monotonic() + 15
        while not all(_gone(pid) for pid in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert all(_gone(pid) for pid in pids), pids


@pytest.mark.slow
def test_sigterm_while_the_workers_start_ends_with_status_0(memory):
    """A signal before a worker's server listens for it is kept for the server,
    which stops as soon as it is up."""
    for _ in range(3):
        with serving(memory) as service:
            service.process.send_signal(signal.SIGTERM)
            _, stderr = service.process.communicate(timeout=60)
            assert service.process.returncode == 0, stderr
