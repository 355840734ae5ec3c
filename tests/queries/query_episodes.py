"""Memories learned from episodes the tests write in the CRAM log format."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional

from memory_builder import learn
from memory_builder.log_writer import Episode
from queries.notation import parse_designator


@dataclass
class Experience:
    """One executed goal: context, pattern, parameters (CRAM notation), outcome."""

    pattern: list
    parameters: dict
    failure: Optional[str] = None
    context: str = "GOAL-ACHIEVE"
    designators: dict = field(default_factory=dict)

    def __post_init__(self):
        self.designators = {k: parse_designator(v) for k, v in self.parameters.items()}


def write_episode(folder: Path, experiences: list[Experience], seed: int = 0) -> Path:
    """One episode: each goal under a failure handler that catches its failure."""
    ep = Episode(seed=seed)
    t = 0.0
    for exp in experiences:
        handler = ep.begin_task("WITH-FAILURE-HANDLING", start=t)
        goal = ep.begin_task(exp.context, start=t + 0.1, parent=handler,
                             goal_pattern=exp.pattern, parameters=exp.designators)
        if exp.failure:
            ep.fail(goal, exp.failure, time=t + 0.5)
            ep.catch(handler, goal)
        ep.end_task(goal, end=t + 0.8, success=exp.failure is None)
        ep.end_task(handler, end=t + 0.9)
        t += 1.0
    ep.write(folder)
    return folder


