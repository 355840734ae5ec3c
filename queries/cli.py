"""``robot-memory success|expect|complete|query|serve``: the plan queries from the shell.

``serve`` is the service that answers them over HTTP.

Designators are written in CRAM notation (:mod:`queries.json_api`).  With
``--json`` each command prints one JSON object on stdout, the one the service
answers with, for scripts and for plans in other languages.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from memory_builder.errors import MemoryFormatError, NotAMemoryError
from memory_builder.escaping import for_terminal, lines_for_terminal
from memory_builder.machine import usable_cores

from .notation import DesignatorSyntaxError

if TYPE_CHECKING:  # the memory (numpy, the log readers) is imported when a command runs, not by --help
    from .robot_memory import RobotMemory


def _parameters(specs: list[str] | None) -> dict[str, str]:
    from .robot_memory import QueryError

    out = {}
    for spec in specs or []:
        key, sep, text = spec.partition("=")
        if not sep or not key:
            raise QueryError(f"--parameter expects KEY=DESIGNATOR, got {spec!r}")
        out[key] = text
    return out


def _emit(args: argparse.Namespace, data: dict, text: str) -> None:
    print(json.dumps(data, ensure_ascii=False) if args.json else text)


def _success(args: argparse.Namespace, memory: RobotMemory) -> None:
    from . import json_api

    answer = json_api.success(memory, args.task, args.goal, _parameters(args.parameter))
    lines = [f"P(success) = {answer['success']:.4f}"]
    lines += [f"P({for_terminal(f['value'])}) = {f['probability']:.4f}" for f in answer["failures"]]
    if not answer["experience"]:
        lines.append("(no experience with this task and these parameters)")
    _emit(args, answer, "\n".join(lines))


def _expect(args: argparse.Namespace, memory: RobotMemory) -> None:
    from . import json_api

    answer = json_api.expect(memory, args.location, args.task, args.goal, args.property)
    ranking = answer["ranking"]
    text = "\n".join(f"{r['probability']:.4f}  {for_terminal(r['value'])}" for r in ranking) or "(no experience)"
    _emit(args, answer, text)


def _complete(args: argparse.Namespace, memory: RobotMemory) -> None:
    from . import json_api
    from .robot_memory import QueryError

    params = _parameters(args.parameter)
    if len(params) != 1:
        raise QueryError("complete needs exactly one --parameter KEY=DESIGNATOR")
    ((key, text),) = params.items()
    answer = json_api.complete(memory, key, text, args.task, args.goal, args.max)
    lines = [f"{c['probability']:.4f}  {for_terminal(c['designator'])}" for c in answer["candidates"]]
    if not answer["experience"]:
        lines.append("(no experience with this designator)")
    _emit(args, answer, "\n".join(lines))


def _query(args: argparse.Namespace, memory: RobotMemory) -> None:
    from . import json_api

    success = {"yes": True, "no": False, None: None}[args.success]
    answer = json_api.query(
        memory, args.query, args.task, args.goal, _parameters(args.parameter), success, args.evidence or ()
    )
    lines = [f"{r['probability']:.4f}  {for_terminal(r['atom'])}" for r in answer["results"]]
    if not answer["experience"]:
        lines.append("(no experience with this evidence)")
    _emit(args, answer, "\n".join(lines))


def _handler(command: Callable[[argparse.Namespace, RobotMemory], None]) -> Callable[[argparse.Namespace], int]:
    def handle(args: argparse.Namespace) -> int:
        from .robot_memory import QueryError, RobotMemory

        try:
            memory = RobotMemory(args.memory, method=args.method)
            command(args, memory)
        except (NotAMemoryError, MemoryFormatError, QueryError, DesignatorSyntaxError) as exc:
            print(f"robot-memory {args.command}: {lines_for_terminal(str(exc))}", file=sys.stderr)
            return 2
        return 0

    return handle


def _serve(args: argparse.Namespace) -> int:
    try:
        from .service import serve  # FastAPI and uvicorn: only this command needs them
    except ImportError as exc:
        if (exc.name or "").split(".")[0] not in ("fastapi", "uvicorn", "starlette", "pydantic"):
            raise
        print(f"robot-memory serve: {exc}; install the service: pip install 'robot-memory[service]'", file=sys.stderr)
        return 2
    from .robot_memory import QueryError

    kept = {} if args.cached_answers is None else {"cached_answers": args.cached_answers}
    if kept and args.cached_answers < 0:
        print(f"robot-memory serve: --cached-answers must be 0 or more, not {args.cached_answers}", file=sys.stderr)
        return 2
    try:
        return serve(
            args.memory, args.host, args.port, method=args.method, poll=args.poll, workers=args.workers, **kept
        )
    except (NotAMemoryError, MemoryFormatError, QueryError) as exc:
        print(f"robot-memory serve: {exc}", file=sys.stderr)
        return 2


def register(subparsers: Any) -> None:
    """Add the ``success``, ``expect``, ``complete``, ``query`` and ``serve`` commands to ``subparsers``."""

    def common(parser: argparse.ArgumentParser, task_required: bool) -> None:
        parser.add_argument("--memory", required=True, metavar="DIR", help="memory directory")
        parser.add_argument("--task", required=task_required, help="task name, e.g. ACHIEVE")
        parser.add_argument(
            "--goal", required=task_required, metavar="PATTERN", help='goal pattern, e.g. "OBJECT-IN-HAND ?OBJ"'
        )
        parser.add_argument("--method", default="FastExact", help="pracmln inference method")
        parser.add_argument("--json", action="store_true", help="print one JSON object")

    p = subparsers.add_parser("success", help="P(success) of a parametrised plan (listing 4.30)")
    common(p, True)
    p.add_argument(
        "--parameter",
        action="append",
        metavar="KEY=DESIGNATOR",
        help="goal parameter in CRAM notation (repeatable; none: the task's parameterless runs)",
    )
    p.set_defaults(handler=_handler(_success))

    p = subparsers.add_parser("expect", help="objects expected at a location (listing 4.29)")
    common(p, False)
    p.add_argument("--location", required=True, metavar="DESIGNATOR", help="location designator")
    p.add_argument(
        "--property", default="object.TYPE", metavar="KEY", help="flattened property to rank (default object.TYPE)"
    )
    p.set_defaults(handler=_handler(_expect))

    p = subparsers.add_parser("complete", help="complete a designator (thesis section 6.3)")
    common(p, False)
    p.add_argument(
        "--parameter",
        action="append",
        metavar="KEY=DESIGNATOR",
        required=True,
        help="the goal parameter to complete, in CRAM notation",
    )
    p.add_argument("--max", type=int, default=5, metavar="N", help="candidates to print")
    p.set_defaults(handler=_handler(_complete))

    p = subparsers.add_parser("query", help="a general query (listing 6.1)")
    common(p, False)
    p.add_argument(
        "--query",
        action="append",
        required=True,
        metavar="QUERY",
        help="a predicate, atom or formula to infer, e.g. 'failure(Task,?f)' (repeatable)",
    )
    p.add_argument("--parameter", action="append", metavar="KEY=DESIGNATOR", help="goal parameter (repeatable)")
    p.add_argument("--success", choices=("yes", "no"), help="the task succeeded (yes) or failed (no)")
    p.add_argument("--evidence", action="append", metavar="ATOM", help="one more evidence atom (repeatable)")
    p.set_defaults(handler=_handler(_query))

    p = subparsers.add_parser("serve", help="answer queries over HTTP, picking up what learn adds")
    p.add_argument("--memory", required=True, metavar="DIR", help="memory directory")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default: loopback only)")
    p.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free port)")
    p.add_argument("--method", default="FastExact", help="pracmln inference method")
    p.add_argument("--poll", type=float, default=0.5, metavar="SECONDS", help="how often to look for a new memory")
    p.add_argument(
        "--workers", type=int, default=usable_cores(), metavar="N", help="processes answering (default: one per core)"
    )
    p.add_argument(
        "--cached-answers",
        type=int,
        metavar="N",
        help="answers each worker keeps for questions asked again (default 2,000; 0: none)",
    )
    p.set_defaults(handler=_serve)
