"""Whether an OWL file is a semrec CRAM log (docs/real-logs.md).

Several knowrob formats share semrec's vocabulary (``knowrob:taskContext``,
``subAction``, time points) but not its meaning; learned as CRAM logs they
give memories of one meaningless formula or of no task at all.  The checks,
in order, each with the message a user reads:

* **no task** -- nothing has a ``taskContext`` (e.g. the 2013 pre-semrec
  execution logs of knowrob_mongo);
* **knowrob_sim / Unreal** -- the file's classes or individuals are in the
  namespace of the Unreal (``unreal_log.owl``) or Gazebo (``knowrob_sim.owl``)
  loggers of human demonstrations: their "tasks" are contact and grasp events;
* **cram_cloud_logger** -- every one of several tasks has the same context
  (the experiment name, e.g. ``TableSetting``), the action type being only in
  the class (CRAM's 2018+ NEEM logger);
* **no CRAM context** -- no context is a Lisp symbol as CRAM prints it (upper
  case, e.g. ``GOAL-ACHIEVE``, ``REPLACEABLE-FUNCTION-NAVIGATE``).

    >>> looks_like_cram_context("WITH-FAILURE-HANDLING"), looks_like_cram_context("Contact-Table-Cup")
    (True, False)
"""

from __future__ import annotations

import re
from collections import Counter

from .errors import LogError
from .owl_reader import OwlLog

_CRAM_CONTEXT = re.compile(r"[A-Z0-9][A-Z0-9*+/<>=:.!?_-]*")
#: namespace fragment -> what a file using it is (first match wins: Unreal logs use knowrob_sim too)
_OTHER_LOGGERS = (
    ("unreal_log.owl", "an Unreal (RobCoG) log of a human VR episode"),
    ("knowrob_sim.owl", "a knowrob_sim (Gazebo) log of a human demonstration"),
)


def looks_like_cram_context(context: str) -> bool:
    """Return whether a context name is one as CRAM's Lisp hooks send it (upper-case symbol)."""
    return bool(_CRAM_CONTEXT.fullmatch(context))


def _examples(names, n: int = 3) -> str:
    return ", ".join(repr(x) for x in list(names)[:n])


def is_cram_cloud_logger(log: OwlLog) -> bool:
    """Return whether the file looks like a cram_cloud_logger NEEM.

    That is: several tasks, all with one context that is not a CRAM context (the
    experiment's name), and none of the namespaces of the other loggers (module
    docstring).
    """
    contexts = {t.context for t in log.tasks.values()}
    return (
        len(log.tasks) > 1
        and len(contexts) == 1
        and not looks_like_cram_context(next(iter(contexts)))
        and not any(fragment in ns for fragment, _ in _OTHER_LOGGERS for ns in log.namespaces)
    )


def check_cram_log(log: OwlLog) -> None:
    """Raise :class:`LogError` if ``log`` is not a semrec CRAM log (module docstring).

    The error names the file and what it looks like.
    """
    what = "not a semrec CRAM log"
    if not log.tasks:
        classes = [c for c, _ in Counter(log.classes).most_common() if c != "TimePoint"]
        raise LogError(
            log.path,
            what,
            "no individual has a knowrob:taskContext, so there is no task to learn"
            + (
                f" (its individuals are of the classes {_examples(classes)}; a pre-semrec execution log?)"
                if classes
                else ""
            ),
        )
    contexts = Counter(t.context for t in log.tasks.values())
    for fragment, description in _OTHER_LOGGERS:
        namespace = next((ns for ns in sorted(log.namespaces) if fragment in ns), None)
        if namespace:
            raise LogError(
                log.path,
                what,
                f"this looks like {description}: it uses the namespace {namespace} "
                f"and its {len(log.tasks)} 'tasks' are events such as "
                f"{_examples(sorted(contexts))}, not CRAM plan contexts",
            )
    if len(log.tasks) > 1 and len(contexts) == 1 and not looks_like_cram_context(next(iter(contexts))):
        raise LogError(
            log.path,
            what,
            f"all {len(log.tasks)} tasks have the taskContext "
            f"{next(iter(contexts))!r}: this looks like a cram_cloud_logger episode (NEEM), "
            "whose taskContext is the experiment name and whose action types are only classes",
        )
    if not any(looks_like_cram_context(c) for c in contexts):
        raise LogError(
            log.path,
            what,
            f"none of its {len(contexts)} task contexts is a CRAM context "
            f"(an upper-case Lisp symbol such as GOAL-ACHIEVE); they are {_examples(sorted(contexts))}",
        )
