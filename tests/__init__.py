"""The test suite (``make test``).  A package so that the tests import their
shared helpers as ``tests.helpers.<module>`` (see :mod:`tests.helpers`)."""
