"""Experiences in CRAM notation, written as episodes by memory_builder's log writer."""
from __future__ import annotations

from pathlib import Path
from typing import Optional

from memory_builder.log_writer import Goal, write_goals
from queries.notation import parse_designator


def Experience(pattern: list, parameters: dict, failure: Optional[str] = None,
               context: str = "GOAL-ACHIEVE") -> Goal:
    """A goal whose parameters are given in CRAM notation."""
    return Goal(pattern, {k: parse_designator(v) for k, v in parameters.items()}, failure, context)


def write_episode(folder: Path, experiences: list[Goal], seed: int = 0) -> Path:
    write_goals(folder, experiences, seed)
    return folder
