"""A thin client of the query service (``robot-memory serve``; docs/service.md).

Standard library only: a plan's process need not install FastAPI to ask.
Answers are the service's JSON, as dictionaries (:mod:`queries.json_api`).

    >>> client = MemoryClient("http://127.0.0.1:8765")                 # doctest: +SKIP
    >>> client.success("ACHIEVE", "OBJECT-IN-HAND ?OBJ", {"?OBJ": "(an object (type mug))"})  # doctest: +SKIP
    {'experience': True, 'success': 0.62, 'failures': [...]}
    >>> for candidate in client.completions("?OBJ", "(an object (type mug))"):  # doctest: +SKIP
    ...     if grasp(candidate["designator"]):
    ...         break                                   # otherwise the service gives the next one
"""

from __future__ import annotations

import contextlib
import http.client
import json
import threading
from collections.abc import Iterator, Mapping, Sequence
from typing import Any
from urllib.parse import quote, urlsplit

#: What sending on a kept-alive connection the server has closed raises.
_STALE = (http.client.RemoteDisconnected, BrokenPipeError, ConnectionResetError)


class ServiceError(RuntimeError):
    """The service refused a request, or could not be reached.

    ``status`` is 4xx when the question was refused, 5xx when the service
    failed, and None when it could not be reached.
    """

    def __init__(self, status: int | None, message: str) -> None:
        super().__init__(f"{status or 'no answer'}: {message}")
        self.status, self.message = status, message


class MemoryClient:
    """The service at ``url``; one kept-alive connection per thread."""

    def __init__(self, url: str = "http://127.0.0.1:8765", timeout: float = 60.0) -> None:
        parts = urlsplit(url)
        if parts.scheme != "http" or not parts.hostname:
            raise ValueError(f"expected a URL such as http://127.0.0.1:8765, not {url!r}")
        self.url, self.timeout = url, timeout
        self._host, self._port = parts.hostname, parts.port or 80
        self._local = threading.local()

    def _connection(self) -> http.client.HTTPConnection:
        connection = getattr(self._local, "connection", None)
        if connection is None:
            connection = http.client.HTTPConnection(self._host, self._port, timeout=self.timeout)
            self._local.connection = connection
        return connection

    def request(self, method: str, path: str, body: Mapping[str, Any] | None = None) -> Any:
        """One request; the decoded JSON answer (None for an empty one)."""
        data = None if body is None else json.dumps(body).encode("utf-8")
        headers = {"Content-Type": "application/json"} if data is not None else {}
        for attempt in (1, 2):  # a kept-alive connection the server closed meanwhile: once more on a new one
            connection = None
            reused = getattr(self._local, "connection", None) is not None
            try:
                connection = self._connection()
                connection.request(method, path, body=data, headers=headers)
                response = connection.getresponse()
                payload = response.read()
                break
            except (ConnectionError, http.client.HTTPException, OSError) as exc:
                if connection is not None:
                    connection.close()
                self._local.connection = None
                stale = reused and isinstance(exc, _STALE)
                if attempt == 2 or not stale:  # never send a question twice that may have been answered
                    raise ServiceError(None, f"{self.url}{path}: {exc}") from exc
        answer = json.loads(payload) if payload else None
        if response.status >= 400:
            message = answer.get("error", payload.decode()) if isinstance(answer, dict) else payload.decode()
            raise ServiceError(response.status, message)
        return answer

    # -- the questions (docs/service.md) --------------------------------------------------

    def info(self) -> dict:
        """Which memory answers: generation, formulas, episodes."""
        return self.request("GET", "/memory")

    def success(self, task: str, goal: str, parameters: Mapping[str, str] | None = None) -> dict:
        """Ask P(success) of ``task`` for goal pattern ``goal`` with these ``parameters`` (``POST /success``)."""
        return self.request("POST", "/success", {"task": task, "goal": goal, "parameters": dict(parameters or {})})

    def expect(
        self, location: str, task: str | None = None, goal: str | None = None, property_key: str = "object.TYPE"
    ) -> dict:
        """Ask which values of ``property_key`` are expected at ``location`` (``POST /expect``)."""
        question = {"location": location, "task": task, "goal": goal, "property": property_key}
        return self.request("POST", "/expect", question)

    def query(
        self,
        queries: Sequence[str] | str,
        task: str | None = None,
        goal: str | None = None,
        parameters: Mapping[str, str] | None = None,
        success: bool | None = None,
        evidence: Sequence[str] = (),
    ) -> dict:
        """Ask a general query given a task, goal, parameters, outcome and further evidence (``POST /query``)."""
        question = {
            "queries": [queries] if isinstance(queries, str) else list(queries),
            "task": task,
            "goal": goal,
            "parameters": dict(parameters or {}),
            "success": success,
            "evidence": list(evidence),
        }
        return self.request("POST", "/query", question)

    def complete(
        self, parameter: str, designator: str, task: str | None = None, goal: str | None = None, count: int = 5
    ) -> dict:
        """Return the ``count`` best completions at once."""
        question = {"parameter": parameter, "designator": designator, "task": task, "goal": goal, "count": count}
        return self.request("POST", "/complete", question)

    def completions(
        self, parameter: str, designator: str, task: str | None = None, goal: str | None = None
    ) -> Iterator[dict]:
        """Yield completions one at a time, each asked for when the plan wants the next.

        They come from a session of the service, ended when the loop ends.
        """
        question = {"parameter": parameter, "designator": designator, "task": task, "goal": goal}
        answer = self.request("POST", "/completions", question)
        path = f"/completions/{quote(answer['session'], safe='')}"
        try:
            while answer["candidate"] is not None:
                yield answer["candidate"]
                answer = self.request("POST", f"{path}/next")
        finally:
            with contextlib.suppress(ServiceError):  # forgotten already (idle): nothing to end
                self.request("DELETE", path)
