"""``robot-memory success|expect|complete``: the plan queries from the shell.

Designators are written in CRAM notation; a bare property list such as
``'(:type :mug) (:at ((:on "Cupboard")))'`` is an object designator unless a
word of the parameter's name says otherwise (``?LOC``, ``?GOAL-LOCATION`` →
location, ``?ACTION-DESIGNATOR`` → action; ``?BLOCK`` stays an object).  With ``--json``
each command prints one JSON object on stdout, for scripts and for plans in
other languages.
"""

from __future__ import annotations

import json
import sys
from itertools import islice

from memory_builder import MemoryFormatError, NotAMemoryError

from .notation import DesignatorSyntaxError, parse_designator, to_cram
from .robot_memory import QueryError, RobotMemory

#: The kind of a goal parameter's designator by the words of its variable, as
#: CRAM names them (``?LOC``, ``?PUTDOWN-LOCATION``, ``?ACTION-DESIGNATOR``, ...).
KIND_BY_WORD = {"LOC": "location", "LOCATION": "location", "ACTION": "action", "HUMAN": "human", "PERSON": "human"}


def _kind_for(parameter: str) -> str:
    """``?OBJ``, ``?BLOCK`` -> object; ``?LOC``, ``?GOAL-LOC`` -> location; ..."""
    words = parameter.lstrip("?").upper().split("-")
    return next((KIND_BY_WORD[w] for w in words if w in KIND_BY_WORD), "object")


#: The most flattened properties a designator given on the command line may have
#: (docs/hardening.md); queries grow with the properties the memory knows.
MAX_PROPERTIES = 1000


def _designator(text: str, kind: str, what: str):
    designator = parse_designator(text, default_kind=kind)
    if len(designator.flatten()) > MAX_PROPERTIES:
        raise QueryError(f"{what} has {len(designator.flatten())} properties, more than the limit of {MAX_PROPERTIES}")
    return designator


def _parameters(specs: list[str]) -> dict:
    out = {}
    for spec in specs or []:
        key, sep, text = spec.partition("=")
        if not sep or not key:
            raise QueryError(f"--parameter expects KEY=DESIGNATOR, got {spec!r}")
        out[key] = _designator(text, _kind_for(key), f"--parameter {key}")
    return out


def _emit(args, data: dict, text: str) -> None:
    print(json.dumps(data, ensure_ascii=False) if args.json else text)


def _success(args, memory: RobotMemory) -> None:
    estimate = memory.success_probability(args.task, args.goal, _parameters(args.parameter))
    lines = [f"P(success) = {estimate.success:.4f}"]
    lines += [f"P({name}) = {p:.4f}" for name, p in estimate.failures.ranking]
    if not estimate.experience:
        lines.append("(no experience with this task and these parameters)")
    _emit(args, estimate.to_json(), "\n".join(lines))


def _expect(args, memory: RobotMemory) -> None:
    location = _designator(args.location, "location", "--location")
    ranking = memory.expected_objects(location, args.task, args.goal, property_key=args.property)
    text = "\n".join(f"{p:.4f}  {v}" for v, p in ranking.ranking) or "(no experience)"
    _emit(args, ranking.to_json(), text)


def _complete(args, memory: RobotMemory) -> None:
    params = _parameters(args.parameter)
    if len(params) != 1:
        raise QueryError("complete needs exactly one --parameter KEY=DESIGNATOR")
    if args.max < 0:
        raise QueryError(f"--max must be 0 or more, not {args.max}")
    ((key, designator),) = params.items()
    candidates = list(islice(memory.complete(designator, args.task, args.goal, key), args.max))
    experience = (
        candidates[0].experience
        if candidates
        else memory.other_key(designator.flatten(), args.task, args.goal, key, 0.0).experience
    )
    lines = [f"{c.probability:.4f}  {to_cram(c.designator)}" for c in candidates]
    if not experience:
        lines.append("(no experience with this designator)")
    _emit(args, {"experience": experience, "candidates": [c.to_json() for c in candidates]}, "\n".join(lines))


def _handler(command):
    def handle(args) -> int:
        try:
            memory = RobotMemory(args.memory, method=args.method)
            command(args, memory)
        except (NotAMemoryError, MemoryFormatError, QueryError, DesignatorSyntaxError) as exc:
            print(f"robot-memory {args.command}: {exc}", file=sys.stderr)
            return 2
        return 0

    return handle


def register(subparsers) -> None:
    def common(parser, task_required: bool):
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
