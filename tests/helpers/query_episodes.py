"""Experiences in CRAM notation, written as episodes by memory_builder's log writer."""

from __future__ import annotations

from pathlib import Path

from memory_builder.log_writer import Goal, PoseStamped, write_goals
from queries.notation import parse_designator


def experience(
    pattern: list, parameters: dict, failure: str | None = None, context: str = "GOAL-ACHIEVE", posed: bool = False
) -> Goal:
    """A goal whose parameters are given in CRAM notation; ``posed`` gives every
    parameter a ``POSE`` in the map frame, as a real perception result has."""
    poses = {k: {"POSE": PoseStamped("map", (1.5, 0.25, 0.9))} for k in parameters} if posed else {}
    return Goal(pattern, {k: parse_designator(v) for k, v in parameters.items()}, failure, context, poses)


def write_episode(folder: Path, experiences: list[Goal], seed: int = 0) -> Path:
    write_goals(folder, experiences, seed)
    return folder
