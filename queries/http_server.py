"""The HTTP server under the query service: uvicorn, guarded for a long life (docs/service.md, "Limits").

uvicorn's defaults suit a service behind a proxy; ``robot-memory serve`` is
often reached directly, by plans on the robot and by anything else on its
network, and runs for months.  This module runs uvicorn with:

* **a deadline for each request** (:data:`REQUEST_READ_SECONDS`): a
  connection that opens and sends nothing, or sends its request a byte at a
  time, is closed when the deadline passes (uvicorn itself only times out
  connections idle *between* requests, after :data:`KEEP_ALIVE_SECONDS`);
* **a bound on connections** (:data:`MAX_CONNECTIONS`): when it is reached,
  the connection idle the longest is closed to make room, so idle sockets
  cannot starve the others; the process's file-descriptor limit is raised to
  its hard limit at start;
* **a bound on concurrent requests** (:data:`MAX_CONCURRENT`): more get
  uvicorn's 503;
* **a clean shutdown**: SIGTERM or SIGINT stop accepting, requests under way
  get :data:`SHUTDOWN_GRACE_SECONDS` to be answered and are then cut, and
  the process exits with status 0 (uvicorn re-raises the signal, so a
  supervisor saw -15).
"""

from __future__ import annotations

import contextlib
import resource
import signal
import socket
import threading
import time
from collections.abc import Iterator
from typing import Any

import h11
import uvicorn
from uvicorn.protocols.http.h11_impl import H11Protocol

#: Seconds a connection has to send a whole request, from its first byte (or its opening).
REQUEST_READ_SECONDS = 10.0
#: Seconds a connection may stay idle between requests (uvicorn's timeout_keep_alive).
KEEP_ALIVE_SECONDS = 5
#: Open connections at most; the longest idle one is closed to make room for another.
MAX_CONNECTIONS = 512
#: Requests handled at once at most; more are answered 503 at once.
MAX_CONCURRENT = 256
#: Seconds requests under way get to finish after SIGTERM, before they are cut.
SHUTDOWN_GRACE_SECONDS = 5


class GuardedH11Protocol(H11Protocol):
    """uvicorn's h11 protocol with a request deadline and a bound on connections."""

    def connection_made(self, transport: Any) -> None:  # type: ignore[override]
        """Start a new connection's request deadline; past :data:`MAX_CONNECTIONS`, close the longest idle one."""
        super().connection_made(transport)
        self._read_timer: Any = None
        self.idle_since = time.monotonic()
        self._start_read_timer()
        if len(self.connections) > MAX_CONNECTIONS:
            idle = [c for c in self.connections if isinstance(c, GuardedH11Protocol) and c is not self and c.idle()]
            if idle:
                min(idle, key=lambda c: c.idle_since).close_idle()

    def idle(self) -> bool:
        """Whether no request is being received or answered."""
        answering = self.cycle is not None and not self.cycle.response_complete
        return self.conn.their_state is h11.IDLE and not answering

    def close_idle(self) -> None:
        """Close this idle connection to make room, unless it is closing already."""
        if not self.transport.is_closing():
            self.transport.close()

    def _start_read_timer(self) -> None:
        if self._read_timer is None:
            self._read_timer = self.loop.call_later(REQUEST_READ_SECONDS, self._read_timeout)

    def _stop_read_timer(self) -> None:
        if self._read_timer is not None:
            self._read_timer.cancel()
            self._read_timer = None

    def _read_timeout(self) -> None:
        self._read_timer = None
        if self.conn.their_state in (h11.IDLE, h11.SEND_BODY) and not self.transport.is_closing():
            self.transport.close()  # the request did not arrive in time

    def data_received(self, data: bytes) -> None:
        """Receive ``data``; a request must arrive whole within :data:`REQUEST_READ_SECONDS` of its start."""
        if self.conn.their_state is h11.IDLE:
            self._start_read_timer()  # a new request starts: it has REQUEST_READ_SECONDS to arrive
        super().data_received(data)
        if self.conn.their_state not in (h11.IDLE, h11.SEND_BODY):
            self._stop_read_timer()

    def on_response_complete(self) -> None:
        """Note that the connection is idle from now, then let uvicorn finish the response."""
        self.idle_since = time.monotonic()
        super().on_response_complete()

    def connection_lost(self, exc: Exception | None) -> None:
        """Cancel the request deadline, then let uvicorn handle the lost connection."""
        self._stop_read_timer()
        super().connection_lost(exc)


#: Set by a SIGTERM or SIGINT that came before the server listened for them
#: (:func:`stop_early`): the server then shuts down as soon as it is up.
STOP_REQUESTED = threading.Event()


def stop_early(signum: int, frame: Any) -> None:
    """Remember the signal for the server: the handler of a process about to serve."""
    STOP_REQUESTED.set()


class Server(uvicorn.Server):
    """uvicorn's server, exiting normally after SIGTERM or SIGINT instead of raising the signal again.

    It does so once it has shut down, also after a signal that came while the
    process was still starting (:func:`stop_early`).
    """

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        """Handle SIGINT and SIGTERM while serving, without raising them again; stop at once if one came early."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        handled = (signal.SIGINT, signal.SIGTERM)
        original = {sig: signal.signal(sig, self.handle_exit) for sig in handled}
        if STOP_REQUESTED.is_set():  # a signal before these handlers: stop now
            self.handle_exit(signal.SIGTERM, None)
        try:
            yield
        finally:
            for sig, handler in original.items():
                signal.signal(sig, handler)


def raise_file_limit() -> int:
    """Raise the soft limit on open files to the hard one; return the limit now.

    Idle sockets each take a descriptor.
    """
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if hard != resource.RLIM_INFINITY and soft < hard:
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(resource.RLIMIT_NOFILE, (hard, hard))
            soft = hard
    return soft


def make_server(app: Any) -> Server:
    """Return the guarded server of ``app`` (module docstring), not yet running."""
    config = uvicorn.Config(
        app,
        http=GuardedH11Protocol,
        log_level="warning",
        access_log=False,
        limit_concurrency=MAX_CONCURRENT,
        timeout_keep_alive=KEEP_ALIVE_SECONDS,
        timeout_graceful_shutdown=SHUTDOWN_GRACE_SECONDS,
    )
    return Server(config)


def run(app: Any, *sockets: socket.socket) -> None:
    """Serve ``app`` on the listening ``sockets`` until SIGTERM or SIGINT."""
    raise_file_limit()
    make_server(app).run(sockets=list(sockets))
