"""What this machine gives a process: the cores it may use (for worker processes).

>>> usable_cores() >= 1
True
"""

from __future__ import annotations

import os


def usable_cores() -> int:
    """Return the number of cores this process may run on (its CPU affinity, else all)."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
