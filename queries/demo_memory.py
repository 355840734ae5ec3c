"""A small memory of ten plan executions, for the demo and the README's examples.

As on a real robot, every object designator carries the pose perception gave
it (in the map frame, so learned as a hard-coded pose).  The memory is
learned into a new temporary folder unless one is given; a given folder is
replaced only if this module made it (it holds :data:`MARKER`), so a demo
never deletes anything of its caller's.

    >>> memory_dir = learn_demo_memory()                 # doctest: +SKIP
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from memory_builder import learn
from memory_builder.log_writer import Goal, PoseStamped, write_goals

from .notation import parse_designator

PICK = [["OBJECT-IN-HAND", "?OBJ"]]
PERCEIVE = [["A", "?OBJ-DESIG"]]
NOT_FOUND = "CRAM-PLAN-FAILURES:OBJECT-NOT-FOUND"
UNREACHABLE = "CRAM-PLAN-FAILURES:MANIPULATION-POSE-UNREACHABLE"
#: the file that marks a folder as made by :func:`learn_demo_memory`
MARKER = ".robot-memory-demo"

#: (goal, object designator, failure): what the robot did in the demo kitchen.
EXPERIENCE = [
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PICK, '(an object (type mug) (at (a location (on "Cupboard") (name "pancake_table"))))', None),
    (
        PICK,
        '(an object (type mug) (at (a location (on "Dishwasher") (name "drawer_sinkblock_dishwasher"))))',
        UNREACHABLE,
    ),
    (PICK, '(an object (type plate) (at (a location (on "Cupboard") (name "pancake_table"))))', None),
    (PICK, '(an object (type fork) (at (a location (on "Drawer") (name "drawer_island_left_upper"))))', None),
    (PERCEIVE, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type bowl) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type mug) (at (a location (on "Cupboard") (name "kitchen_sink_block"))))', None),
    (PERCEIVE, '(an object (type fork) (at (a location (on "Drawer") (name "drawer_island_left_upper"))))', NOT_FOUND),
]


def _fresh(out: Path | None) -> Path:
    if out is None:
        return Path(tempfile.mkdtemp(prefix="robot-memory-demo-"))
    if out.exists():
        if not (out / MARKER).is_file():
            raise FileExistsError(f"{out} exists and was not made by the demo; give a new folder")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    return out


def learn_demo_memory(out: str | Path | None = None, verbose: bool = False) -> Path:
    """Write the demo's plan executions as a CRAM log and learn them.

    Return the memory's directory (``out/memory``).
    """
    out = _fresh(None if out is None else Path(out))
    (out / MARKER).write_text("made by queries.demo_memory; replaced by the next demo run\n", encoding="utf-8")
    goals: list[Goal] = []
    for pattern, designator, failure in EXPERIENCE:
        context = "GOAL-ACHIEVE" if pattern is PICK else "GOAL-PERCEIVE-OBJECT"
        key = "?OBJ" if pattern is PICK else "?OBJ-DESIG"
        pose = {key: {"POSE": PoseStamped("map", (1.2, 0.4 + 0.1 * len(goals), 0.9))}}
        goals.append(Goal(pattern, {key: parse_designator(designator)}, failure, context, pose))
    write_goals(out / "episode-1", goals)
    summary = learn([out / "episode-1"], out / "memory")
    if verbose:
        print(f"  {summary.line()}")
    return out / "memory"
