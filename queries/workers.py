"""Serving on every core: worker processes forked after the memory is opened (docs/service.md, "Workers").

``robot-memory serve --workers N`` opens the memory once, binds the port and
then forks N workers.  Each is the HTTP server of :mod:`queries.http_server`
on a listening socket of its own on that port (SO_REUSEPORT), and the
kernel spreads new connections over them by their addresses (where the
system has no SO_REUSEPORT, all share one socket and take turns as they
come).  The memory opened before the fork is the workers' until a save
makes a new generation: pages are shared copy-on-write, so the memory is
neither opened nor held N times at the start.

* **Reloads.** Each worker watches the memory's directory itself
  (:class:`~queries.live_memory.LiveMemory`) and swaps a new generation in
  with one reference, so an answer comes from exactly one generation.
  ``GET /memory`` names it, and the worker that answered.
* **Completion sessions.** A session is a generator in the worker that
  started it; its id names that worker (``w<i>.<token>``).  Each worker also
  listens on a Unix socket of its own, in a directory only this user can
  enter.  A worker asked about another worker's session forwards the request
  there and relays the answer, so a session goes on answering from the
  memory it started with, whichever worker a request reaches.
* **Supervision.** The parent only waits.  SIGTERM or SIGINT is passed on to
  the workers, which stop accepting and finish the requests under way within
  their grace period (:data:`queries.http_server.SHUTDOWN_GRACE_SECONDS`).
  The parent exits with 0 once every worker has exited with 0.  A worker that
  dies is started again; its sessions are lost, and their ids get 404.  A
  worker whose parent is gone (killed with SIGKILL, say) stops as after
  SIGTERM, so no worker outlives its service.
"""

from __future__ import annotations

import contextlib
import http.client
import logging
import os
import shutil
import signal
import socket
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

_log = logging.getLogger("queries.service")
#: How a worker serves: its index, its listening sockets and its forwarder to the others' sessions.
Start = Callable[[int, list[socket.socket], "Forwarder"], None]

#: Seconds after SIGTERM before a worker that has not exited is killed: its grace period, a
#: margin, and its start-up (a worker told to stop while it starts first finishes starting, to
#: answer what reached its socket meanwhile; on a loaded 2-core machine that took over 15 s).
STOP_SECONDS = 45.0
#: A worker that dies within this many seconds of its start is restarted only after as long again ...
RESTART_PAUSE = 1.0
#: ... and when it has done so this many times in a row, the service stops (exit status 1).
QUICK_DEATHS = 3
#: Seconds a forwarded session request may take (the owner's own budget and a margin).
FORWARD_SECONDS = 30.0
#: How often a worker looks whether its parent is still there.
ORPHAN_CHECK_SECONDS = 1.0


def session_prefix(index: int) -> str:
    """Return the start of the ids of the sessions worker ``index`` keeps."""
    return f"w{index}."


def owner_of(session: str) -> int | None:
    """Return the worker a session id names, or None for an id of no worker."""
    head, dot, _ = session.partition(".")
    if not dot or not head.startswith("w") or not head[1:].isdigit():
        return None
    return int(head[1:])


class _UnixConnection(http.client.HTTPConnection):
    """HTTP to a worker's Unix socket."""

    def __init__(self, path: Path, timeout: float) -> None:
        super().__init__("localhost", timeout=timeout)
        self.socket_path = path

    def connect(self) -> None:
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(self.timeout)
        sock.connect(str(self.socket_path))
        self.sock = sock


class Forwarder:
    """Sends a request about another worker's session to that worker (module docstring)."""

    def __init__(self, directory: Path, index: int) -> None:
        self.directory, self.index = directory, index

    def socket_path(self, index: int) -> Path:
        """Where worker ``index`` listens for forwarded requests."""
        return self.directory / f"worker-{index}.sock"

    def forward(self, session: str, method: str, path: str) -> tuple[int, bytes] | None:
        """Forward a request about another worker's session to it; return (status, body) of its answer.

        Return None if the session is this worker's (or names no worker):
        answer it here.  None also if the owner is gone (restarted), and with
        it the session.
        """
        owner = owner_of(session)
        if owner is None or owner == self.index:
            return None
        connection = _UnixConnection(self.socket_path(owner), FORWARD_SECONDS)
        try:
            connection.request(method, path)
            response = connection.getresponse()
            return response.status, response.read()
        except OSError:  # the owner is gone (restarted): so is the session
            return None
        finally:
            connection.close()


def _unix_listener(path: Path) -> socket.socket:
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.bind(str(path))
    sock.listen(128)
    return sock


def _stop_when_orphaned(parent: int) -> None:
    """Start a daemon thread that sends SIGTERM to this worker once its parent ``parent`` is gone."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(ORPHAN_CHECK_SECONDS)
        _log.warning("the service's parent process is gone; worker %d stops", os.getpid())
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, name="robot-memory-orphan-check", daemon=True).start()


def _worker(index: int, start: Start, sockets: list[socket.socket], directory: Path, parent: int) -> int:
    """Run a worker: its own socket for forwarded requests, then serve on its listening socket until told to stop."""
    from . import http_server  # uvicorn: in the worker

    for sig in (signal.SIGTERM, signal.SIGINT):  # until the server installs its own, it is told
        signal.signal(sig, http_server.stop_early)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM, signal.SIGINT})  # held back by the fork
    _stop_when_orphaned(parent)
    sock = sockets[index]
    for other in set(sockets) - {sock}:
        other.close()  # this process's copies only: the parent keeps them for restarts
    forwarder = Forwarder(directory, index)
    path = forwarder.socket_path(index)
    with contextlib.suppress(FileNotFoundError):
        path.unlink()  # a dead predecessor's
    private = _unix_listener(path)
    try:
        start(index, [sock, private], forwarder)
    finally:
        private.close()
    return 0


class Supervisor:
    """The parent of the workers (module docstring)."""

    def __init__(self, start: Start, sockets: list[socket.socket], stop: threading.Event | None = None) -> None:
        """Supervise workers that ``start`` serving, worker ``i`` on ``sockets[i]``.

        ``sockets`` is the same socket for all, or one each; ``stop`` is set by
        a signal that came before :meth:`run` listened for them.
        """
        self.workers, self.start, self.sockets = len(sockets), start, sockets
        self.early_stop = stop or threading.Event()
        self.directory = Path(tempfile.mkdtemp(prefix="robot-memory-serve-"))  # mode 0700
        self.children: dict[int, tuple[int, float]] = {}  # pid -> (worker index, started at)
        self.quick_deaths: dict[int, int] = {}  # worker index -> deaths right after starting, in a row
        self.stopping = False

    def _fork(self, index: int) -> None:
        """Start worker ``index``.

        SIGTERM and SIGINT are held back across the fork, so that the worker
        gets them only once it has its own handlers.
        """
        parent = os.getpid()
        held = {signal.SIGTERM, signal.SIGINT}
        signal.pthread_sigmask(signal.SIG_BLOCK, held)
        try:
            pid = os.fork()
        except BaseException:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, held)
            raise
        if pid == 0:  # the worker: never returns into the parent's code
            code = 1
            try:
                code = _worker(index, self.start, self.sockets, self.directory, parent)
            except BaseException:
                _log.exception("worker %d failed", index)
            finally:
                logging.shutdown()
                os._exit(code)
        self.children[pid] = (index, time.monotonic())
        signal.pthread_sigmask(signal.SIG_UNBLOCK, held)

    def _stop(self, signum: int, frame: Any) -> None:
        self.stopping = True
        for pid in list(self.children):
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGTERM)

    def run(self) -> int:
        """Fork the workers, restart any that dies, and stop them on SIGTERM or SIGINT; the exit status."""
        previous = {sig: signal.signal(sig, self._stop) for sig in (signal.SIGTERM, signal.SIGINT)}
        self.stopping = self.stopping or self.early_stop.is_set()
        failed = False
        try:
            for index in range(self.workers):
                if self.stopping:  # told to stop while starting them
                    break
                self._fork(index)
            while self.children and not self.stopping:
                failed |= self._reap(block=True)
            failed |= self._wait_for_the_rest()
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
            shutil.rmtree(self.directory, ignore_errors=True)
        return 1 if failed else 0

    def _reap(self, block: bool) -> bool:
        """Wait for a worker to exit; restart it unless stopping.  True if one failed."""
        try:
            pid, status = os.waitpid(-1, 0 if block else os.WNOHANG)
        except ChildProcessError:
            self.children.clear()
            return False
        if pid == 0 or pid not in self.children:
            return False
        index, started = self.children.pop(pid)
        code = os.waitstatus_to_exitcode(status)
        if self.stopping:
            if code != 0:
                _log.warning("worker %d (pid %d) exited with %d after SIGTERM", index, pid, code)
            return code != 0
        soon = time.monotonic() - started < RESTART_PAUSE
        quick = self.quick_deaths[index] = self.quick_deaths.get(index, 0) + 1 if soon else 0
        if quick >= QUICK_DEATHS:
            _log.error("worker %d exited with %d right after starting, %d times in a row; stopping", index, code, quick)
            self._stop(signal.SIGTERM, None)
            return True
        _log.warning("worker %d (pid %d) exited with %d; starting it again", index, pid, code)
        if soon:
            time.sleep(RESTART_PAUSE)
        if not self.stopping:
            self._fork(index)
        return False

    def _wait_for_the_rest(self) -> bool:
        """After SIGTERM: wait for every worker, killing those still there after :data:`STOP_SECONDS`."""
        deadline = time.monotonic() + STOP_SECONDS
        failed = False
        while self.children and time.monotonic() < deadline:
            failed |= self._reap(block=False)
            time.sleep(0.05)
        for pid in list(self.children):
            _log.warning(
                "worker %d (pid %d) did not stop within %g s; killed", self.children[pid][0], pid, STOP_SECONDS
            )
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
            failed = True
        self.children.clear()
        return failed
