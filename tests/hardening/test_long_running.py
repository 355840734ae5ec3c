"""A service that runs for months, storage that never deletes what is not its
own, inputs that cannot blow up: each case as an attacker or a long-running
robot would meet it (docs/hardening.md)."""

from __future__ import annotations

import gc
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from memory_builder import Memory, learn
from memory_builder.designator import Designator
from memory_builder.log_writer import Goal, write_goals
from memory_builder.storage import StorageError
from memory_builder.training import MAX_DESIGNATOR_PROPERTIES
from queries import RobotMemory, json_api, parse_designator
from queries.client import MemoryClient, ServiceError
from queries.live_memory import LiveMemory
from queries.notation import DesignatorSyntaxError
from queries.robot_memory import QueryTimeout
from robot_memory_cli.main import main

SCRIPT = Path(sys.executable).with_name("robot-memory")
TASK, GOAL = "ACHIEVE", "OBJECT-IN-HAND ?OBJ"
MUG = "(an object (type mug) (color red))"


def grasp(kind: str = "MUG", failure: str | None = None, extra: tuple = ()) -> Goal:
    props = (("TYPE", kind), ("COLOR", "RED"), *extra)
    return Goal([["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": Designator("object", props)}, failure)


def files(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` (links followed), by relative path."""
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file() and p.name != ".lock"
    }


@pytest.fixture
def episodes(tmp_path):
    return [write_goals(tmp_path / f"ep{i}", [grasp(), grasp("CUP", "DROPPED")], seed=i) for i in range(3)]


# -- storage --------------------------------------------------------------------------------


def test_a_generations_link_to_another_memory_is_refused_and_that_memory_kept(tmp_path, episodes):
    learn(episodes[:1], tmp_path / "other")
    learn(episodes[1:2], tmp_path / "mine")
    before = files(tmp_path / "other")
    shutil.rmtree(tmp_path / "mine" / "generations")
    (tmp_path / "mine" / "generations").symlink_to(tmp_path / "other" / "generations")
    with pytest.raises(StorageError, match="generations is a symbolic link"):
        learn(episodes[2:], tmp_path / "mine", on_error="abort")
    assert files(tmp_path / "other") == before
    assert Memory.open(tmp_path / "other").damaged() == []


def test_a_copy_made_with_links_followed_learns_and_deletes_nothing(tmp_path, episodes):
    learn(episodes[:2], tmp_path / "memory")
    subprocess.run(["cp", "-rL", str(tmp_path / "memory"), str(tmp_path / "copy")], check=True)
    assert not (tmp_path / "copy" / "current").is_symlink()
    current = files(tmp_path / "copy" / "current")
    original = files(tmp_path / "memory")
    summary = learn(episodes[2:], tmp_path / "copy")
    assert summary.learned and not summary.failed
    kept = [files(g) for g in (tmp_path / "copy" / "generations").iterdir()]
    assert current in kept  # the copied generation is the previous one now
    assert Memory.open(tmp_path / "copy").episodes.keys() > Memory.open(tmp_path / "memory").episodes.keys()
    assert files(tmp_path / "memory") == original


def test_clean_never_deletes_when_current_points_outside_the_memory(tmp_path, episodes):
    from memory_builder import storage

    learn(episodes[:1], tmp_path / "other")
    learn(episodes[1:], tmp_path / "mine")
    generations = sorted(p.name for p in (tmp_path / "mine" / "generations").iterdir())
    other = next((tmp_path / "other" / "generations").iterdir())
    (tmp_path / "mine" / "current").unlink()
    (tmp_path / "mine" / "current").symlink_to(other)
    storage.clean(tmp_path / "mine")
    assert sorted(p.name for p in (tmp_path / "mine" / "generations").iterdir()) == generations


def test_a_memory_directory_that_is_a_link_loop_gets_a_clear_error(tmp_path, episodes, capsys):
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    assert main(["learn", str(episodes[0]), "--memory", str(tmp_path / "loop")]) == 2
    assert "a symbolic link loop" in capsys.readouterr().err


@pytest.mark.parametrize("timeout", ["-1", "nan", "inf", "soon"])
def test_an_impossible_lock_timeout_is_refused(tmp_path, episodes, timeout, capsys):
    with pytest.raises(SystemExit) as exited:
        main(["learn", str(episodes[0]), "--memory", str(tmp_path / "m"), "--lock-timeout", timeout])
    assert exited.value.code == 2
    assert "lock timeout" in capsys.readouterr().err
    assert not (tmp_path / "m").exists()


# -- reading ------------------------------------------------------------------------------------


def _learn_in_a_subprocess(path: Path, memory: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    """``robot-memory learn`` with a timeout of its own: a regression hangs, and the test fails instead."""
    command = [str(SCRIPT), "learn", str(path), "--memory", str(memory), "--json"]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout)


def test_a_log_that_is_a_link_to_dev_zero_is_refused_at_once(tmp_path, episodes):
    (tmp_path / "zero").mkdir()
    (tmp_path / "zero" / "log.owl").symlink_to("/dev/zero")
    done = _learn_in_a_subprocess(tmp_path / "zero" / "log.owl", tmp_path / "memory")
    assert done.returncode == 1 and "a character device, not a regular file" in done.stderr


def test_a_fifo_is_refused_at_once(tmp_path):
    (tmp_path / "fifo").mkdir()
    os.mkfifo(tmp_path / "fifo" / "log.owl")
    started = time.monotonic()
    done = _learn_in_a_subprocess(tmp_path / "fifo" / "log.owl", tmp_path / "memory")
    assert done.returncode == 1 and "a FIFO (named pipe), not a regular file" in done.stderr
    assert time.monotonic() - started < 30  # not the 120 s episode budget


def test_a_designator_with_too_many_properties_costs_only_itself(tmp_path):
    """1,000 properties would make 499,500 pairs; the designator is left out,
    before a pair is made, with a note; the episode's other tasks are learned."""
    crowded = tuple((f"P{i}", f"v{i}") for i in range(1000))
    write_goals(tmp_path / "ep", [grasp(), grasp("CUP", extra=crowded)])
    summary = learn([tmp_path / "ep"], tmp_path / "memory")
    assert summary.learned and not summary.failed
    assert any(f"1002 properties, more than the limit of {MAX_DESIGNATOR_PROPERTIES}" in n for n in summary.notices)
    memory = Memory.open(tmp_path / "memory")
    assert memory.formula_count < 50
    assert not any(k.startswith("object.P") for f in memory.task_counts for k, _ in f.properties)
    strict = learn([tmp_path / "ep"], tmp_path / "strict", strict=True)
    assert strict.failed and "strict mode" in strict.failed[0][1]


# -- questions ----------------------------------------------------------------------------------


@pytest.fixture
def memory_dir(tmp_path, episodes):
    learn(episodes, tmp_path / "memory")
    return tmp_path / "memory"


def test_questions_over_the_limits_are_refused_before_any_inference(memory_dir, monkeypatch):
    memory = RobotMemory(memory_dir)
    many = {f"?P{i}": MUG for i in range(json_api.MAX_PARAMETERS + 1)}
    with pytest.raises(json_api.QueryTooLarge, match="goal parameters, more than the limit"):
        json_api.success(memory, TASK, GOAL, many)
    crowded = "(an object " + " ".join(f"(p{i} v)" for i in range(json_api.MAX_PROPERTIES + 1)) + ")"
    with pytest.raises(json_api.QueryTooLarge, match="properties, more than the limit"):
        json_api.success(memory, TASK, GOAL, {"?OBJ": crowded})
    from queries import robot_memory

    monkeypatch.setattr(robot_memory, "MAX_SELECTED_FORMULAS", 2)
    with pytest.raises(json_api.QueryTooLarge, match="formulas true, more than the limit of 2"):
        json_api.success(memory, TASK, GOAL, {"?OBJ": MUG})


def test_a_question_does_not_wait_past_its_budget_behind_another(memory_dir):
    memory = RobotMemory(memory_dir)
    with memory.lock:  # another question's inference, taking long
        started = time.monotonic()
        with pytest.raises(QueryTimeout, match="busy with other questions"), memory.budget(0.2):
            memory.success_probability(TASK, GOAL, {"?OBJ": parse_designator(MUG)})
        assert time.monotonic() - started < 5
    with memory.budget(30):  # and with the memory free, it is answered
        assert memory.success_probability(TASK, GOAL, {"?OBJ": parse_designator(MUG)}).experience


def test_many_queries_leave_no_garbage_behind(memory_dir):
    """FastExact parked every object in the permanent generation during an
    inference (gc.freeze): the garbage of each query piled up in the oldest
    generation, +30 MB per 1,000 queries.  Now what is left is collected."""
    memory = RobotMemory(memory_dir)
    mug = {"?OBJ": parse_designator(MUG)}
    for _ in range(50):
        memory.success_probability(TASK, GOAL, mug)
    gc.collect()
    before = len(gc.get_objects())
    for _ in range(300):
        memory.success_probability(TASK, GOAL, mug)
    after_queries = len(gc.get_objects())
    assert after_queries - before < 20_000  # the collector kept up (the frozen version: about 300 x 2,500)
    assert gc.get_freeze_count() == 0


#: pieces of CRAM notation, its print form among them, and of what is not
TOKENS = ["#<", "(", ")", ">", ":", "a ", "an ", "object ", "location ", "OBJECT-DESIGNATOR ", "{1}", "{", "}"]
TOKENS += ['"x"', '"', "|k|", "|", ":type ", "mug ", "'", ",", ";", "\n", " ", "make-designator ", "1.0 ", "\\", "\x00"]


@settings(max_examples=1000, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=16).map("".join), st.sampled_from(["object", "location", None]))
def test_any_text_parses_or_gets_a_clear_error(text, kind):
    """A fuzz of CRAM notation (nested print forms ``#<#<#<>>>`` crashed the parser)."""
    try:
        parsed = parse_designator(text, default_kind=kind) if kind else parse_designator(text)
    except DesignatorSyntaxError as exc:
        assert str(exc)
    else:
        assert isinstance(parsed, Designator)


@pytest.mark.parametrize("text", ["#<#<#<>>>", "(:at #<#<#<>>>)", "#<OBJECT-DESIGNATOR ((:AT #<#<>>)) {1}>"])
def test_nested_print_forms_get_a_clear_error(text):
    with pytest.raises(DesignatorSyntaxError):
        parse_designator(text, default_kind="object")


def test_text_that_is_not_utf8_is_a_clear_error_on_the_command_line(memory_dir, capsys):
    assert main(["success", "--memory", str(memory_dir), "--task", "A\udcff", "--goal", GOAL]) == 2
    assert "the task is not valid text" in capsys.readouterr().err


def test_control_characters_from_a_log_reach_the_terminal_escaped(tmp_path, capsys):
    hostile = "MUG\x1b]0;owned\x07\x1b[2J"
    write_goals(tmp_path / "ep", [grasp(hostile)])
    learn([tmp_path / "ep"], tmp_path / "memory")
    asked = ["--memory", str(tmp_path / "memory"), "--task", TASK, "--goal", GOAL]
    completion = ["complete", *asked, "--parameter", "?OBJ=(an object (color red))"]
    assert main(["expect", *asked, "--location", "(a location)"]) == 0
    assert main(completion) == 0
    printed = capsys.readouterr().out
    assert "\x1b" not in printed and "\\x1b" in printed
    assert main([*completion, "--json"]) == 0
    candidates = json.loads(capsys.readouterr().out)["candidates"]
    assert hostile.lower() in candidates[0]["designator"].lower()  # JSON stays exact


# -- the service ----------------------------------------------------------------------------------


@contextmanager
def in_process_service(directory: Path):
    """The guarded server in a thread on a free loopback port; yields (client, port, server)."""
    from queries import http_server, service

    live = LiveMemory(directory, poll=0.05)
    sock = service._bind("127.0.0.1", 0)
    server = http_server.make_server(service.create_app(live))
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.01)
    try:
        yield MemoryClient(f"http://127.0.0.1:{sock.getsockname()[1]}"), sock.getsockname()[1], server
    finally:
        server.should_exit = True
        thread.join(timeout=30)
        sock.close()


def test_surrogates_and_oversized_questions_get_4xx_not_500(memory_dir):
    with in_process_service(memory_dir) as (client, _, _):
        with pytest.raises(ServiceError) as error:
            client.success("A\ud800", GOAL, {"?OBJ": MUG})
        assert error.value.status == 400 and "not valid text" in error.value.message
        with pytest.raises(ServiceError) as error:
            client.success(TASK, GOAL, {f"?P{i}": MUG for i in range(1000)})
        assert error.value.status == 422 and "more than the limit of 16" in error.value.message
        assert client.success(TASK, GOAL, {"?OBJ": MUG})["experience"]


def test_idle_and_slow_connections_cannot_starve_the_service(memory_dir, monkeypatch):
    from queries import http_server

    monkeypatch.setattr(http_server, "MAX_CONNECTIONS", 40)
    monkeypatch.setattr(http_server, "REQUEST_READ_SECONDS", 1.0)
    with in_process_service(memory_dir) as (client, port, _):
        idle = [socket.create_connection(("127.0.0.1", port)) for _ in range(60)]  # more than the bound
        slow = socket.create_connection(("127.0.0.1", port))
        slow.sendall(b"POST /success HTTP/1.1\r\nHost: x\r\n")  # and never the rest
        try:
            assert client.success(TASK, GOAL, {"?OBJ": MUG})["experience"]  # room is made for it
            slow.settimeout(5)
            assert slow.recv(1024) == b""  # closed once its second to send the request was over
        finally:
            for s in [*idle, slow]:
                s.close()


def test_sigterm_answers_what_is_under_way_and_exits_with_0(memory_dir):
    command = [str(SCRIPT), "serve", "--memory", str(memory_dir), "--port", "0"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = process.stdout.readline()
        url = line.split(" on ")[1].split()[0]
        client = MemoryClient(url)
        assert client.success(TASK, GOAL, {"?OBJ": MUG})["experience"]
        idle = socket.create_connection(("127.0.0.1", int(url.rsplit(":", 1)[1])))  # a keep-alive client
        started = time.monotonic()
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=30)
        idle.close()
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 0, stderr
    assert time.monotonic() - started <= 10
    assert "Traceback" not in stderr
