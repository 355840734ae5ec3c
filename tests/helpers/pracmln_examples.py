"""pracmln's example projects, each MLN and database loaded once per test process.

Parsing meals' 19,591 formulas takes pracmln about half a minute, and two
tests use it (``test_speedups`` and ``test_thesis_examples``); both carry
``xdist_group(MEALS)``, so ``--dist loadgroup`` runs them in one worker, which
parses it once.  The loaded MLN is shared: a test must not change it (both
only materialise it, which copies).
"""

from __future__ import annotations

import functools
import os

from pracmln import MLN, Database
from pracmln.utils import locs

#: the xdist group of the tests that load the meals example
MEALS = "pracmln-meals"


def project(name: str) -> str:
    """Return the path of pracmln's example project ``name`` (its ``.pracmln`` file)."""
    return os.path.join(locs.examples, name, name + ".pracmln")


@functools.cache
def load(path: str, mln_name: str, db_name: str, grammar: str, logic: str) -> tuple[MLN, list[Database]]:
    """Return the MLN ``mln_name`` and the databases ``db_name`` of the project at ``path``, parsed once."""
    mln = MLN.load(f"{path}:{mln_name}", grammar=grammar, logic=logic)
    return mln, Database.load(mln, f"{path}:{db_name}")
