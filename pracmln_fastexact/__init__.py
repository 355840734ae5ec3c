"""FastExact: exact inference for conjunctive Markov logic networks (thesis ch. 5).

FastExact is a pracmln inference method; the package also holds the
compatibility layer that makes pracmln 1.2.4 work on Python 3.11
(:mod:`pracmln_fastexact.compat`).

Importing this package applies the compatibility layer
(:func:`pracmln_fastexact.compat.apply`; ``PRACMLN_FASTEXACT_SPEEDUPS=off`` keeps
pracmln's own hot spots) and registers the method id ``FastExact`` in
``pracmln.mln.methods.InferenceMethods``, so ``MLNQuery(method='FastExact')``
and pracmln's query GUI offer it.
"""

from . import compat

compat.apply()  # before anything imports pracmln: it does not import on Python 3.11 without the repairs
from .grounding import ConjunctionGrounder, FastExactGrounding, NotConjunctiveError  # noqa: E402
from .inference import FastExact  # noqa: E402

__version__ = "0.1.0"
__all__ = ["FastExact", "ConjunctionGrounder", "FastExactGrounding", "NotConjunctiveError", "example_path", "register"]

METHOD_ID = "FastExact"
METHOD_NAME = "FastExact (exact, conjunctive MLNs)"


def example_path(name: str) -> str:
    """Return the path of an MLN or database bundled with this package.

    The bundled files are ``pizza.mln`` and ``pizza.db`` (thesis listing 2.5).
    """
    from importlib import resources

    return str(resources.files(__name__) / "examples" / name)


def register() -> None:
    """Add FastExact to pracmln's inference methods (idempotent).

    pracmln's modules share one ``InferenceMethods`` object, so its three
    dicts are extended in place (see the docs/pracmln-on-python311.md §8).
    """
    from pracmln.mln.methods import InferenceMethods

    InferenceMethods.id2clazz[METHOD_ID] = FastExact
    InferenceMethods.id2name[METHOD_ID] = METHOD_NAME
    InferenceMethods.name2id[METHOD_NAME] = METHOD_ID


register()
