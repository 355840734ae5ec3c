"""Which robot run a log records, whatever its bytes say (beyond the thesis).

The memory learns each episode once.  Telling episodes apart by their bytes
is not enough for real logs:

* five runs of the public real logs are there twice (``-raw``): as first
  committed and as later edited by hand, with other namespaces, a collision
  relabelled, an annotation added (docs/real-logs.md);
* a run first learned from its OWL file alone is the same run when its
  designator dump turns up later.

Counting such a file again would count the robot's experience twice.  What
such edits leave alone is what the logger wrote while the robot ran: semrec
names every task individual with a random identifier (16 alphanumerics, 8 in
2014) and stamps its start and end.  The run is therefore the set of the
log's ``(task name, start, end)``, whatever the namespaces, the task classes,
the outcomes or the documents.

>>> from memory_builder.owl_reader import RawTask
>>> first = [RawTask("CRAMAction_4am5ZJtr", "GRASP", start=3.5, end=4.0), RawTask("CRAMAction_Ab1", "PERCEIVE")]
>>> edited = [RawTask("CRAMAction_Ab1", "PERCEIVE-OBJECT"), RawTask("CRAMAction_4am5ZJtr", "GRASP", start=3.5, end=4.0)]
>>> run_identity(first) == run_identity(edited)
True
>>> run_identity(first) == run_identity(first[:1])
False
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

from .owl_reader import RawTask


def _time(value: float | None) -> str:
    return "" if value is None else repr(value)


def run_identity(tasks: Iterable[RawTask]) -> str:
    """Return the SHA-256 of the sorted ``(task name, start, end)`` of every task individual of a log."""
    digest = hashlib.sha256()
    for name, start, end in sorted((t.local_name, _time(t.start), _time(t.end)) for t in tasks):
        digest.update(f"{name}\0{start}\0{end}\n".encode())
    return digest.hexdigest()
