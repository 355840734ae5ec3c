"""FastExact: exact inference for conjunctive Markov logic networks (thesis ch. 5),
as a pracmln inference method, plus the compatibility layer that makes
pracmln 1.2.4 work on Python 3.11 (:mod:`pracmln_fastexact.compat`)."""
from . import compat  # noqa: F401  (must run before anything imports pracmln)

__version__ = "0.1.0"
