"""Importing the project's modules changes nothing in the process: no logging
handler or filter, no thread, no signal handler, no environment variable, no
warnings filter of ours, and no pracmln (only ``pracmln_fastexact`` applies
the compatibility layer, documented in docs/pracmln-on-python311.md)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

PACKAGES = ("memory_builder", "queries", "sim_eval", "robot_memory_cli")

CHECK = textwrap.dedent(
    """
    import importlib, json, logging, os, pkgutil, signal, sys, threading, warnings

    OURS = {packages!r}
    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGCHLD, signal.SIGPIPE)

    def state():
        root = logging.getLogger()
        return {{
            "root handlers": [repr(h) for h in root.handlers],
            "root filters": [repr(f) for f in root.filters],
            "root level": root.level,
            "threads": sorted(t.name for t in threading.enumerate()),
            "signals": [repr(signal.getsignal(s)) for s in SIGNALS],
            "environment": sorted(os.environ.items()),
            "cwd": os.getcwd(),
        }}

    def our_filters():
        return [repr(f) for f in warnings.filters if getattr(f[2], "__module__", "").split(".")[0] in OURS
                or (f[3] is not None and str(f[3]).split(".")[0] in OURS)]

    before = state()
    names = []
    for package in OURS:
        module = importlib.import_module(package)
        names += [m.name for m in pkgutil.walk_packages(module.__path__, package + ".")]
    for name in names:
        importlib.import_module(name)
    after = state()
    print(json.dumps({{
        "modules": len(names),
        "changed": {{k: [before[k], after[k]] for k in before if before[k] != after[k]}},
        "our warnings filters": our_filters(),
        "pracmln": sorted(m for m in sys.modules if m == "pracmln" or m.startswith("pracmln.")),
    }}))
    """
).format(packages=PACKAGES)


def test_importing_every_module_changes_nothing_in_the_process():
    done = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=300, check=True)
    found = json.loads(done.stdout.strip().splitlines()[-1])
    assert found["modules"] > 60
    assert found["changed"] == {}
    assert found["our warnings filters"] == []
    assert found["pracmln"] == []
