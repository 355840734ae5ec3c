"""The query service: ``robot-memory serve`` (docs/service.md).

A CRAM plan is Lisp; it asks its memory over HTTP, as the thesis's
robot_memory answered plans from a long-running process.  The service keeps
the memory open (:class:`~queries.live_memory.LiveMemory`, which picks up
what ``robot-memory learn`` saves) and answers with the JSON the CLI prints
with ``--json`` (:mod:`queries.json_api`):

* ``POST /success``, ``/expect``, ``/query``, ``/complete``: one question each;
* ``POST /completions`` starts a completion session and answers its best
  candidate; ``POST /completions/{session}/next`` the next one, after a
  failed attempt; ``DELETE /completions/{session}`` ends it;
* ``GET /memory``: which memory answers, and which worker; ``GET /openapi.json``
  and ``/docs``: the schema.

With ``--workers N`` (the default: one per core) N processes answer, forked
after the memory is opened (:mod:`queries.workers`).

A bad request gets a 4xx answer ``{"error": "..."}`` naming what is wrong;
an unexpected failure a 500 of the same shape, and the service goes on.  It
binds the loopback address unless told otherwise.  FastAPI (with uvicorn)
gives the validation and the OpenAPI schema; it is imported only here.
"""

from __future__ import annotations

import importlib.metadata
import logging
import os
import secrets
import signal
import socket
import threading
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import quote

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, ConfigDict, Field
from starlette.exceptions import HTTPException

from memory_builder import MemoryFormatError
from memory_builder.escaping import for_terminal

from . import json_api
from .live_memory import LiveMemory
from .notation import DesignatorSyntaxError
from .robot_memory import QueryError, QueryTimeout, QueryTooLarge
from .workers import Forwarder, Supervisor, session_prefix

_log = logging.getLogger("queries.service")

#: The largest request body accepted, in bytes (docs/hardening.md).
MAX_BODY = 1_000_000
#: Completion sessions kept; the least recently used goes first.
MAX_SESSIONS = 1000
#: Seconds after which an unused completion session is forgotten.
SESSION_IDLE = 600.0
#: Seconds one request may take, waiting for other requests' inferences included (docs/hardening.md).
REQUEST_SECONDS = 10.0


# -- requests and answers (the OpenAPI schema) ---------------------------------------------


class _Request(BaseModel):
    model_config = ConfigDict(extra="forbid")


class SuccessRequest(_Request):
    """A ``POST /success`` question: a task, its goal pattern and its goal parameters in CRAM notation."""

    task: str = Field(examples=["ACHIEVE"])
    goal: str = Field(examples=["OBJECT-IN-HAND ?OBJ"])
    parameters: dict[str, str] = Field(default_factory=dict, examples=[{"?OBJ": "(an object (type mug))"}])


class ExpectRequest(_Request):
    """A ``POST /expect`` question: a location in CRAM notation, perhaps a task, and the property asked about."""

    location: str = Field(examples=["(a location (on counter))"])
    task: str | None = None
    goal: str | None = None
    property: str = "object.TYPE"


class QueryRequest(_Request):
    """A ``POST /query`` question: the queries, and evidence from a task, its parameters, outcome and atoms."""

    queries: list[str] = Field(min_length=1, examples=[["failure(Task,?f)"]])
    task: str | None = None
    goal: str | None = None
    parameters: dict[str, str] = Field(default_factory=dict)
    success: bool | None = None
    evidence: list[str] = Field(default_factory=list)


class CompletionRequest(_Request):
    """A ``POST /completions`` question: a goal parameter's key and its designator to complete, perhaps a task."""

    parameter: str = Field(examples=["?OBJ"])
    designator: str = Field(examples=["(an object (type mug))"])
    task: str | None = None
    goal: str | None = None


class CompleteRequest(CompletionRequest):
    """A ``POST /complete`` question: a completion question and how many candidates to answer."""

    count: int = Field(5, ge=0, le=1000)


class Ranked(BaseModel):
    """A value of a distribution and its probability."""

    value: str
    probability: float


class SuccessAnswer(BaseModel):
    """P(success) of a task and the distribution over its failures (listing 4.30)."""

    experience: bool
    success: float
    failures: list[Ranked]


class DistributionAnswer(BaseModel):
    """Values with probabilities, most probable first (listing 4.29)."""

    experience: bool
    ranking: list[Ranked]


class AtomProbability(BaseModel):
    """A ground query atom and its probability."""

    atom: str
    probability: float


class QueryAnswer(BaseModel):
    """The ground atoms of a general query and their probabilities (listing 6.1)."""

    experience: bool
    results: list[AtomProbability]


class Step(BaseModel):
    """One property a completion added, with the probabilities of its key and value."""

    key: str
    key_probability: float
    value: str
    value_probability: float


class Candidate(BaseModel):
    """A completed designator in CRAM notation, its probability and the steps that made it."""

    designator: str
    probability: float
    steps: list[Step]
    experience: bool


class CompleteAnswer(BaseModel):
    """The best completions of a designator, best first (thesis 6.3)."""

    experience: bool
    candidates: list[Candidate]


class SessionAnswer(BaseModel):
    """A completion session's id and its next candidate."""

    session: str
    experience: bool
    #: the next completion; null when the session has none left
    candidate: Candidate | None
    #: how many candidates the session has given
    produced: int


class MemoryAnswer(BaseModel):
    """Which memory answers (its directory, generation, size, when it was opened) and which worker."""

    directory: str
    generation: str
    formulas: int
    taskless_formulas: int
    episodes: int
    loaded_at: float
    reloads: int
    method: str
    #: the worker process that answered (0 with one worker) and its pid
    worker: int = 0
    pid: int = 0


class ErrorAnswer(BaseModel):
    """A refused or failed request: what is wrong."""

    error: str


# -- completion sessions ------------------------------------------------------------------


@dataclass
class _Session:
    walk: json_api.CompletionWalk
    lock: threading.Lock = field(default_factory=threading.Lock)
    used: float = field(default_factory=time.monotonic)


class _UnknownSession(LookupError):
    pass


class Sessions:
    """Completion walks by id, the least recently used forgotten first."""

    def __init__(self, limit: int = MAX_SESSIONS, idle: float = SESSION_IDLE, prefix: str = "") -> None:
        #: the start of every id (names the worker that keeps them, :mod:`queries.workers`)
        self.limit, self.idle, self.prefix = limit, idle, prefix
        self._sessions: OrderedDict[str, _Session] = OrderedDict()
        self._lock = threading.Lock()

    def add(self, session: _Session) -> str:
        """Keep ``session`` under a new id and return the id; beyond ``limit``, the least recently used goes."""
        key = self.prefix + secrets.token_urlsafe(12)
        with self._lock:
            self._expire()
            self._sessions[key] = session
            while len(self._sessions) > self.limit:
                self._sessions.popitem(last=False)
        return key

    def get(self, key: str) -> _Session:
        """Return the session with id ``key``, now the most recently used; raise if it is not kept."""
        with self._lock:
            self._expire()
            session = self._sessions.get(key)
            if session is None:
                raise _UnknownSession(
                    f"no completion session {key!r} (ended, idle for over {self.idle:g} s, or never started)"
                )
            session.used = time.monotonic()
            self._sessions.move_to_end(key)
            return session

    def remove(self, key: str) -> None:
        """Forget the session with id ``key``; raise if it is not kept."""
        with self._lock:
            if self._sessions.pop(key, None) is None:
                raise _UnknownSession(f"no completion session {key!r}")

    def _expire(self) -> None:
        now = time.monotonic()
        while self._sessions:
            key, oldest = next(iter(self._sessions.items()))
            if now - oldest.used <= self.idle:
                break
            del self._sessions[key]


def _step(session: _Session) -> dict[str, Any]:
    """Return the session's next candidate, as :class:`SessionAnswer` without the id.

    The step is taken within the request's time budget (a step cut short by
    it ends the walk: the caller forgets the session).
    """
    if not session.lock.acquire(timeout=REQUEST_SECONDS):
        raise QueryTimeout(f"the session was busy with another request for {REQUEST_SECONDS:g} s; ask again")
    try:  # a walk is a generator: one step at a time
        with session.walk.memory.budget(REQUEST_SECONDS):
            candidate = session.walk.next()
            return {"experience": session.walk.experience, "candidate": candidate, "produced": session.walk.produced}
    finally:
        session.lock.release()


# -- the application ----------------------------------------------------------------------


def _error(status: int, message: str) -> JSONResponse:
    return JSONResponse({"error": message}, status_code=status)


def _validation_message(exc: RequestValidationError) -> str:
    parts = []
    for problem in exc.errors():
        where = ".".join(str(p) for p in problem.get("loc", ()) if p != "body") or "body"
        parts.append(f"{where}: {problem.get('msg', 'invalid')}")
    return "bad request: " + "; ".join(parts)


class _BodyLimit:
    """Refuse request bodies over ``limit`` bytes and of unknown length before they are read (ASGI middleware)."""

    def __init__(self, app: Any, limit: int) -> None:
        self.app, self.limit = app, limit

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] == "http":
            headers = dict(scope["headers"])
            length = headers.get(b"content-length")
            problem = None
            if length is None and b"chunked" in headers.get(b"transfer-encoding", b""):
                problem = (411, "send the body with a Content-Length")
            elif length is not None and (not length.isdigit() or int(length) > self.limit):
                problem = (413, f"request body over the limit of {self.limit} bytes")
            if problem:
                await _error(*problem)(scope, receive, send)
                return
        await self.app(scope, receive, send)


class _WorkerHeader:
    """Name the worker that received each request in the answer's ``X-Robot-Memory-Worker`` header (ASGI middleware)."""

    def __init__(self, app: Any, worker: int) -> None:
        self.app, self.header = app, (b"x-robot-memory-worker", str(worker).encode())

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def named(message: dict) -> None:
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message.get("headers", []), self.header]}
            await send(message)

        await self.app(scope, receive, named)


def create_app(
    live: LiveMemory, sessions: Sessions | None = None, forwarder: Forwarder | None = None, worker: int = 0
) -> FastAPI:
    """Return the service's FastAPI application answering from ``live``.

    As worker ``worker`` of several, it has a ``forwarder`` to the others' sessions.
    """
    sessions = sessions or Sessions()
    app = FastAPI(
        title="robot-memory",
        version=importlib.metadata.version("robot-memory"),
        summary="The questions a CRAM plan asks its memory (thesis sections 4.6 and 6.3).",
        responses={400: {"model": ErrorAnswer}, 404: {"model": ErrorAnswer}, 422: {"model": ErrorAnswer}},
    )
    app.add_middleware(_BodyLimit, limit=MAX_BODY)
    app.add_middleware(_WorkerHeader, worker=worker)
    _add_error_handlers(app)
    _add_questions(app, live, worker)
    _add_sessions(app, live, sessions, forwarder)
    return app


def _add_error_handlers(app: FastAPI) -> None:
    """Every refusal as the JSON error shape, with its status."""

    @app.exception_handler(HTTPException)
    async def http_error(request: Request, exc: HTTPException) -> JSONResponse:  # unknown path, wrong method
        return _error(exc.status_code, f"{request.method} {request.url.path}: {exc.detail}")

    @app.exception_handler(RequestValidationError)
    async def invalid(request: Request, exc: RequestValidationError) -> JSONResponse:
        return _error(422, _validation_message(exc))

    @app.exception_handler(QueryError)
    @app.exception_handler(DesignatorSyntaxError)
    async def bad_question(request: Request, exc: Exception) -> JSONResponse:
        return _error(400, str(exc))

    @app.exception_handler(QueryTooLarge)
    async def too_large(request: Request, exc: QueryTooLarge) -> JSONResponse:
        return _error(422, str(exc))

    @app.exception_handler(QueryTimeout)
    async def too_long(request: Request, exc: QueryTimeout) -> JSONResponse:
        return _error(503, str(exc))

    @app.exception_handler(_UnknownSession)
    async def unknown_session(request: Request, exc: _UnknownSession) -> JSONResponse:
        return _error(404, str(exc.args[0]))

    @app.exception_handler(MemoryFormatError)
    async def damaged(request: Request, exc: MemoryFormatError) -> JSONResponse:
        return _error(503, str(exc))

    @app.exception_handler(Exception)
    async def unexpected(request: Request, exc: Exception) -> JSONResponse:
        _log.exception("%s %s failed", request.method, request.url.path)
        return _error(500, f"internal error ({type(exc).__name__}: {exc}); the service goes on")


def _add_questions(app: FastAPI, live: LiveMemory, worker: int) -> None:
    """Add the memory's description and the questions answered in one request."""

    @app.get("/memory", response_model=MemoryAnswer)
    def memory_info() -> dict:
        """Tell which memory answers now: its generation, size and when it was opened."""
        loaded = live.loaded
        memory = loaded.memory
        return {
            "directory": str(live.directory),
            "generation": loaded.generation.name,
            "formulas": memory.formula_count,
            "taskless_formulas": memory.taskless_formula_count,
            "episodes": memory.episode_count,
            "loaded_at": loaded.loaded_at,
            "reloads": live.reloads,
            "method": loaded.memory.method,
            "worker": worker,
            "pid": os.getpid(),
        }

    @app.post("/success", response_model=SuccessAnswer)
    def success(question: SuccessRequest) -> dict:
        """P(success) of a task with its goal parameters (listing 4.30)."""
        memory = live.memory
        with memory.budget(REQUEST_SECONDS):
            return json_api.success(memory, question.task, question.goal, question.parameters)

    @app.post("/expect", response_model=DistributionAnswer)
    def expect(question: ExpectRequest) -> dict:
        """Rank the objects expected at a location (listing 4.29)."""
        memory = live.memory
        with memory.budget(REQUEST_SECONDS):
            return json_api.expect(memory, question.location, question.task, question.goal, question.property)

    @app.post("/query", response_model=QueryAnswer)
    def query(question: QueryRequest) -> dict:
        """Answer a general query (listing 6.1)."""
        memory = live.memory
        with memory.budget(REQUEST_SECONDS):
            return json_api.query(
                memory,
                question.queries,
                question.task,
                question.goal,
                question.parameters,
                question.success,
                question.evidence,
            )

    @app.post("/complete", response_model=CompleteAnswer)
    def complete(question: CompleteRequest) -> dict:
        """Give the ``count`` best completions of a designator at once (thesis 6.3)."""
        memory = live.memory
        with memory.budget(REQUEST_SECONDS):
            return json_api.complete(
                memory, question.parameter, question.designator, question.task, question.goal, question.count
            )


def _add_sessions(app: FastAPI, live: LiveMemory, sessions: Sessions, forwarder: Forwarder | None) -> None:
    """Add the completion sessions: one candidate per request, the next after a failed attempt.

    A session of another worker is asked there.
    """

    def elsewhere(session: str, method: str, path: str) -> Response | None:
        answer = forwarder.forward(session, method, path) if forwarder is not None else None
        if answer is None:
            return None
        status, body = answer
        return Response(body, status_code=status, media_type="application/json" if body else None)

    @app.post("/completions", response_model=SessionAnswer)
    def start_completion(question: CompletionRequest) -> dict:
        """Start a completion session: its best candidate, and the session's id."""
        walk = json_api.CompletionWalk(
            live.memory, question.parameter, question.designator, question.task, question.goal
        )
        session = _Session(walk)
        first = _step(session)  # a bad question fails here, before a session is kept
        return {"session": sessions.add(session), **first}

    @app.post("/completions/{session}/next", response_model=SessionAnswer)
    def next_completion(session: str) -> Any:
        """Give the session's next candidate (the last attempt failed): null when none is left.

        A session answers from the memory it started with.
        """
        forwarded = elsewhere(session, "POST", f"/completions/{quote(session, safe='')}/next")
        if forwarded is not None:
            return forwarded
        try:
            return {"session": session, **_step(sessions.get(session))}
        except QueryTimeout as exc:  # the walk was cut short: it cannot go on
            sessions.remove(session)
            raise QueryTimeout(f"{exc}; the completion session is ended, start a new one") from exc

    @app.delete("/completions/{session}", status_code=204, response_model=None)
    def end_completion(session: str) -> Response | None:
        """Forget a session (sessions idle for SESSION_IDLE seconds are forgotten anyway)."""
        forwarded = elsewhere(session, "DELETE", f"/completions/{quote(session, safe='')}")
        if forwarded is not None:
            return forwarded
        sessions.remove(session)
        return None


def _bind(host: str, port: int, share: bool = False) -> socket.socket:
    """Return a socket listening on ``host`` and ``port``.

    Its protocol is named (IPPROTO_TCP), for asyncio sets
    TCP_NODELAY only on the connections of such sockets: without it the body of
    every answer on a kept-alive connection waits 40 ms for the client's
    delayed ACK (Nagle's algorithm; uvicorn writes headers and body apart).
    ``share``: one of several sockets on the port (SO_REUSEPORT), among which
    the kernel spreads new connections (:mod:`queries.workers`).
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        if share:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
        sock.bind((host, port))
        sock.listen(128)
    except OSError as exc:
        sock.close()
        raise QueryError(f"cannot listen on {host}:{port}: {exc.strerror or exc}") from exc
    return sock


def _listeners(host: str, port: int, workers: int) -> list[socket.socket]:
    """Return the listening socket of each worker.

    There is one each on the port where the kernel can spread connections over
    them (SO_REUSEPORT), else one for all.
    The port is first taken by a plain socket, so that a port in use -- by
    another service sharing it, too -- is refused, not joined.
    """
    if workers == 1 or not hasattr(socket, "SO_REUSEPORT"):
        return [_bind(host, port)] * workers
    probe = _bind(host, port)
    port = probe.getsockname()[1]
    probe.close()
    sockets: list[socket.socket] = []
    try:
        for _ in range(workers):
            sockets.append(_bind(host, port, share=True))
    except QueryError:
        for sock in sockets:
            sock.close()
        raise
    return sockets


def serve(
    directory: str | Path,
    host: str = "127.0.0.1",
    port: int = 8765,
    poll: float = 0.5,
    workers: int = 1,
    **options: Any,
) -> int:
    """Serve the memory in ``directory`` on ``workers`` processes until SIGTERM or SIGINT (``robot-memory serve``).

    Return the exit status.
    """
    from . import http_server  # uvicorn: only when serving

    logging.basicConfig(level=logging.WARNING, format="robot-memory serve: %(message)s")
    _log.setLevel(logging.INFO)  # reloads are news; every inference's statistics are not
    if workers < 1:
        raise QueryError(f"--workers must be at least 1, not {workers}")
    live = LiveMemory(directory, poll=poll, **options)  # opened once, before any worker is forked
    sockets = _listeners(host, port, workers)
    bound_host, bound_port = sockets[0].getsockname()[:2]
    if not (host.startswith("127.") or host in ("::1", "localhost")):
        _log.warning("listening on %s: anyone who can reach this machine can query the memory", host)
    info = live.loaded
    for sig in (signal.SIGTERM, signal.SIGINT):  # from the moment it is announced, a signal stops it cleanly
        signal.signal(sig, http_server.stop_early)
    print(
        for_terminal(
            f"robot-memory serve: {directory} ({info.generation.name}, {info.memory.formula_count} formulas) "
            f"on http://{bound_host}:{bound_port} with {workers} worker(s) (schema: /openapi.json, /docs)"
        ),
        flush=True,
    )

    def worker(index: int, sockets: list[socket.socket], forwarder: Forwarder | None) -> None:
        live.start()  # the watcher thread: in the process that answers
        try:
            app = create_app(live, Sessions(prefix=session_prefix(index)), forwarder, index)
            http_server.run(app, *sockets)
        finally:
            live.stop()

    try:
        if workers == 1:
            worker(0, sockets, None)
            return 0
        return Supervisor(worker, sockets, http_server.STOP_REQUESTED).run()
    finally:
        for each in set(sockets):
            each.close()
