"""Make pracmln 1.2.4 import and run on Python 3.11 with numpy 2, headless.

pracmln's last release (May 2019) predates Python 3.9; this module repairs it
from the outside, at import time, without touching site-packages.  It is
applied by importing :mod:`pracmln_fastexact` (whose first act is ``from .
import compat``), which this project's packages do wherever they need pracmln.

The items follow the table C1..C12 of ``docs/pracmln-on-python311.md`` §3:

=====  ===============================================================
C1     ``tkinter.filedialog.StringVar`` (removed in 3.9) -- set before
       ``pracmln.mlnquery`` or ``pracmln.mlnlearn`` is imported.
C2     ``collections.Mapping``/``Iterable`` in ``utils.project``.
C3     unhashable logic classes -- identity hashing (a string hash would
       merge distinct ground formulas that print alike, losing weights).
C4     ``sys`` missing in ``mlnlearn``.
C5     ``e.message`` in ``parse_db`` hides every .db parse error.
C6     the GUI settings folder does not exist after a root build.
C7     MCSAT's KeyError for ground formulas whose CNF is a constant.
C8     SAMaxWalkSAT grounding only negative-weight formulas.
C9     GibbsSampler resampling evidence atoms.
C10    mpmath is a hard dependency (checked with a clear message).
C11    ``colorize`` printing ``{''}`` with colored >= 2.
C12    ``import pracmln`` failing where ``sys.stdout`` has no ``buffer``.
C13    ``Exist.copy`` sharing its formula with the source (materialising
       re-ties the source's quantified literals to the copy).
=====  ===============================================================

Also: WCSPInference fails with a clear message when toulbar2 is absent, and
:mod:`.speedups` replaces four of pracmln's hot spots on every query
(materialising the MLN and its weights, re-asserting evidence) by exact,
faster versions.

**Imported lazily.**  pracmln's ``__init__`` imports its learning and query
front ends, and with them tkinter, even to ground one formula.  The package
is therefore put in ``sys.modules`` without running its ``__init__``: the
core (``pracmln.mln``: MLNs, databases, grounding, inference) is imported
and patched, ``MLN``, ``Database`` and the constants are set on the package,
and the first use of any other name the package exports (``MLNQuery``,
``MLNLearn``, ...) runs the real ``__init__``.  ``pracmln.mlnquery`` and
``pracmln.mlnlearn`` get C1 before and C4 after they run, however they are
imported (:class:`_FrontEndFinder`).  A query or learning from the command
line so imports neither tkinter nor pracmln's GUI modules.

Every patch is idempotent; :data:`REPAIRS` lists them all, each with what it
changes and the test that covers it (the table of the docs and the tests
iterate over it), and :data:`APPLIED` the ones that ran.

**Applied explicitly.**  Importing this module changes nothing; :func:`apply`
does, and importing :mod:`pracmln_fastexact` calls it (pracmln does not
import on Python 3.11 without C1-C12).  The speed-ups replace pracmln
methods for everyone in the process; set the environment variable
``PRACMLN_FASTEXACT_SPEEDUPS=off`` before the import to keep pracmln's own
(:data:`SPEEDUPS_VARIABLE`; the answers are the same, only slower).
"""

from __future__ import annotations

import collections.abc
import contextlib
import functools
import importlib.abc
import importlib.machinery
import importlib.util
import io
import os
import sys
import types
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

#: pracmln objects (pracmln has no type stubs): a grounded MRF, one of its variables
#: (ground atom or functional block); a formula or ground formula
MRF = Any
MRFVariable = Any
Formula = Any

APPLIED: list[str] = []
#: ``off`` (or ``0``, ``no``, ``false``) before importing pracmln_fastexact keeps pracmln's own hot spots
SPEEDUPS_VARIABLE = "PRACMLN_FASTEXACT_SPEEDUPS"


@dataclass(frozen=True)
class Repair:
    """One patch: its name, what it changes, and the test that shows it holds."""

    name: str
    target: str
    test: str


_COMPAT_TESTS = "tests/test_compat.py::"
#: Every patch :func:`apply` makes (docs/pracmln-on-python311.md §3 lists C1-C13 in this order).
REPAIRS: tuple[Repair, ...] = (
    Repair("C1", "tkinter.filedialog.StringVar", _COMPAT_TESTS + "test_the_import_repairs_hold"),
    Repair("C2", "pracmln.utils.project.collections", _COMPAT_TESTS + "test_gui_config_dump_creates_its_folder"),
    Repair("C3", "__hash__ of the logic classes", _COMPAT_TESTS + "test_logic_objects_hash_by_identity"),
    Repair("C4", "pracmln.mlnlearn.sys", _COMPAT_TESTS + "test_the_import_repairs_hold"),
    Repair("C5", "pracmln.mln.database.parse_db", _COMPAT_TESTS + "test_db_parse_errors_are_readable"),
    Repair("C6", "pracmln.utils.project.PRACMLNConfig.dump", _COMPAT_TESTS + "test_gui_config_dump_creates_its_folder"),
    Repair(
        "C7", "pracmln.mln.inference.mcsat.MCSAT._initkb", _COMPAT_TESTS + "test_mcsat_survives_constant_cnf_formulas"
    ),
    Repair("C8", "maxwalk.SAMaxWalkSAT.__init__", _COMPAT_TESTS + "test_maxwalksat_sees_positive_formulas"),
    Repair("C9", "pracmln.mln.inference.gibbs.GibbsSampler.Chain", _COMPAT_TESTS + "test_gibbs_keeps_evidence_fixed"),
    Repair("C10", "mpmath (checked)", _COMPAT_TESTS + "test_the_import_repairs_hold"),
    Repair("C11", "pracmln.mln.util.colorize", _COMPAT_TESTS + "test_colorize_prints_no_set_braces"),
    Repair(
        "C12", "sys.stdout while pracmln imports", _COMPAT_TESTS + "test_pracmln_imports_where_stdout_has_no_buffer"
    ),
    Repair(
        "C13", "pracmln.logic.common.Logic.Exist.copy", _COMPAT_TESTS + "test_copying_an_existential_copies_its_formula"
    ),
    Repair(
        "wcsp",
        "pracmln.mln.inference.wcspinfer.WCSPInference",
        _COMPAT_TESTS + "test_wcsp_without_toulbar2_fails_clearly",
    ),
    Repair(
        "speedups",
        "MLN.materialize, MLN.ground, MRF hot spots",
        "tests/fastexact/test_speedups.py::test_the_patch_is_installed",
    ),
)


class PracmlnUnavailable(ImportError):
    """pracmln cannot be imported in this environment."""


#: What to do when pracmln is missing (its own installer fails on modern pip).
INSTALL_HINT = (
    "pracmln 1.2.4 is not installed (its own installer fails on modern pip); install it with "
    "`robot-memory install-pracmln` (or `python -m robot_memory_cli.install_pracmln`)"
)


def _patch_tkinter_stringvar() -> None:
    """C1: pracmln.mlnquery imports StringVar from tkinter.filedialog."""
    try:
        import tkinter
        import tkinter.filedialog
    except ImportError as exc:  # pragma: no cover - depends on the Python build
        raise PracmlnUnavailable(
            "pracmln imports tkinter even for headless use, but this Python has no "
            "tkinter (install your distribution's python3-tk / Tk 8.6)"
        ) from exc
    if not hasattr(tkinter.filedialog, "StringVar"):
        # C1 puts back the name Python 3.9 removed; the stubs know the module without it
        tkinter.filedialog.StringVar = tkinter.StringVar  # type: ignore[attr-defined]
    if "C1" not in APPLIED:
        APPLIED.append("C1")


def _check_mpmath() -> None:
    """C10: without mpmath, pracmln.mln.util never defines fsum/exp/log."""
    if importlib.util.find_spec("mpmath") is None:
        raise PracmlnUnavailable("pracmln needs mpmath (pip install mpmath)")
    APPLIED.append("C10")


def _replace_everywhere(old: Callable, new: Callable) -> None:
    """Rebind every pracmln module global that refers to ``old``."""
    for name, module in list(sys.modules.items()):
        if not name.startswith("pracmln") or module is None:
            continue
        for attr, value in list(vars(module).items()):
            if value is old:
                setattr(module, attr, new)


def _patch_collections() -> None:
    """C2: utils.project.convert uses collections.Mapping/Iterable."""
    from pracmln.utils import project

    shim = types.SimpleNamespace(Mapping=collections.abc.Mapping, Iterable=collections.abc.Iterable)
    project.collections = shim
    APPLIED.append("C2")


def _patch_hashing() -> None:
    """C3: classes defining __eq__ without __hash__ are unhashable in Python 3."""
    from pracmln.logic.common import Logic
    from pracmln.logic.fol import FirstOrderLogic
    from pracmln.logic.fuzzy import FuzzyLogic

    for owner in (Logic, FirstOrderLogic, FuzzyLogic):
        for value in vars(owner).values():
            if isinstance(value, type) and value.__hash__ is None:
                value.__hash__ = object.__hash__
    APPLIED.append("C3")


def _patch_front_end_sys(module: types.ModuleType) -> None:
    """C4: mlnlearn and mlnquery use sys, which `from tkinter import *` no longer provides."""
    if not hasattr(module, "sys"):
        module.sys = sys  # type: ignore[attr-defined]
    if "C4" not in APPLIED:
        APPLIED.append("C4")


#: pracmln's modules that import tkinter: C1 before them, C4 after.
FRONT_ENDS = ("pracmln.mlnlearn", "pracmln.mlnquery")


class _FrontEndLoader(importlib.abc.Loader):
    """Runs a front-end module between C1 and C4 (delegates the rest)."""

    def __init__(self, loader: importlib.abc.Loader) -> None:
        self.loader = loader

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType | None:
        return self.loader.create_module(spec)

    def exec_module(self, module: types.ModuleType) -> None:
        import warnings

        _patch_tkinter_stringvar()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            self.loader.exec_module(module)
        _patch_front_end_sys(module)

    def __getattr__(self, name: str) -> Any:  # get_source, get_filename, ... for tracebacks and inspect
        return getattr(self.loader, name)


class _FrontEndFinder(importlib.abc.MetaPathFinder):
    """Finds ``pracmln.mlnlearn`` and ``pracmln.mlnquery`` as usual, loading them with :class:`_FrontEndLoader`."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: types.ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in FRONT_ENDS:
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _FrontEndLoader(spec.loader)
        return spec


def _lazy_package() -> None:
    """``pracmln`` in ``sys.modules`` without its ``__init__`` run (module docstring)."""
    if not any(isinstance(finder, _FrontEndFinder) for finder in sys.meta_path):
        sys.meta_path.insert(0, _FrontEndFinder())
    if "pracmln" in sys.modules:
        return  # imported already (by us, or whole by someone before us)
    spec = importlib.util.find_spec("pracmln")
    if spec is None or spec.loader is None:
        raise PracmlnUnavailable(INSTALL_HINT, name="pracmln")
    package = importlib.util.module_from_spec(spec)
    loader = spec.loader
    loaded: list[str] = []

    def __getattr__(name: str) -> Any:  # noqa: N807 -- the module-level __getattr__ of the stand-in package
        if name.startswith("__") or loaded:
            raise AttributeError(f"module 'pracmln' has no attribute {name!r}")
        loaded.append(name)
        loader.exec_module(package)  # the real __init__: the front ends, through _FrontEndFinder
        return getattr(package, name)

    package.__getattr__ = __getattr__  # type: ignore[method-assign]  # PEP 562: a module-level __getattr__
    sys.modules["pracmln"] = package
    try:
        from pracmln.mln import constants
        from pracmln.mln.base import MLN
        from pracmln.mln.database import Database
    except BaseException:
        del sys.modules["pracmln"]
        raise
    package.MLN, package.Database = MLN, Database  # type: ignore[attr-defined]
    for name in dir(constants):
        if not name.startswith("_"):
            setattr(package, name, getattr(constants, name))


def _patch_parse_db() -> None:
    """C5: report .db parse errors as MLNParsingError instead of AttributeError."""
    from pracmln.mln import database
    from pracmln.mln.errors import MLNParsingError

    original = database.parse_db
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def parse_db(*args: Any, **kwargs: Any) -> list:
        try:
            return original(*args, **kwargs)
        except AttributeError as exc:
            cause = exc.__context__
            if "message" not in str(exc) or cause is None:
                raise
            raise MLNParsingError(f"cannot parse database: {cause}") from cause

    parse_db._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    # parse_db prints the swallowed traceback before failing; keep stderr clean.
    database.traceback = types.SimpleNamespace(print_exc=lambda *a, **k: None)
    _replace_everywhere(original, parse_db)
    APPLIED.append("C5")


def _patch_config_dump() -> None:
    """C6: PRACMLNConfig.dump fails when pracmln's user data folder is missing."""
    from pracmln.utils.project import PRACMLNConfig

    original = PRACMLNConfig.dump
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def dump(self: PRACMLNConfig) -> None:
        if self.config_file is not None and self.config_file.project is None:
            os.makedirs(self.config_file.resolve_path(), exist_ok=True)
        return original(self)

    dump._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    PRACMLNConfig.dump = dump
    APPLIED.append("C6")


def _patch_mcsat() -> None:
    """C7: drop ground formulas whose CNF became a constant from MCSAT's KB.

    ``MCSAT._initkb`` keeps them in ``gndformulas`` without clause indices, so
    ``_satisfy_subset`` looks up a missing key.  A constant formula only adds a
    constant factor (true) or, if hard and false, makes the evidence
    impossible, which is reported as such.
    """
    from pracmln.logic.common import Logic
    from pracmln.mln.errors import SatisfiabilityException
    from pracmln.mln.inference.mcsat import MCSAT

    original = MCSAT._initkb
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def _initkb(self: MCSAT, *args: Any, **kwargs: Any) -> None:
        original(self, *args, **kwargs)
        keep = []
        for i, gf in enumerate(self.gndformulas):
            if i in self.gf2clauseidx:
                keep.append(i)
            elif isinstance(gf, Logic.TrueFalse) and gf.ishard and gf.truth() == 0:
                raise SatisfiabilityException("MLN is unsatisfiable: a hard formula is false given the evidence")
        self.gf2clauseidx = {new: self.gf2clauseidx[old] for new, old in enumerate(keep)}
        self.gndformulas = [self.gndformulas[i] for i in keep]

    _initkb._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    MCSAT._initkb = _initkb
    APPLIED.append("C7")


def _patch_maxwalksat() -> None:
    """C8: SAMaxWalkSAT must ground positive and hard formulas too.

    The original constructor only collects ``negate(f)`` for ``f.weight < 0``.
    We let it run on a formula list where positive and hard formulas pass
    unchanged and negative ones are negated with a positive weight.
    """
    from pracmln.mln.inference import maxwalk

    original = maxwalk.SAMaxWalkSAT.__init__
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def __init__(  # noqa: N807 -- replaces the method
        self: maxwalk.SAMaxWalkSAT,
        mrf: MRF,
        queries: str | Formula | list[str | Formula] = maxwalk.ALL,
        state: list[float | None] | None = None,
        **params: Any,
    ) -> None:
        grounder_cls = maxwalk.FastConjunctionGrounding

        def grounder(mrf_: MRF, formulas: list[Formula], **kwargs: Any) -> maxwalk.FastConjunctionGrounding:
            fixed = []
            for f in mrf.formulas:
                if f.weight < 0:
                    neg = mrf.mln.logic.negate(f)
                    neg.weight = -f.weight
                    fixed.append(neg.nnf())
                else:
                    fixed.append(f)
            return grounder_cls(mrf, formulas=fixed, **kwargs)

        maxwalk.FastConjunctionGrounding = grounder
        try:
            original(self, mrf, queries, state, **params)
        finally:
            maxwalk.FastConjunctionGrounding = grounder_cls

    __init__._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    maxwalk.SAMaxWalkSAT.__init__ = __init__
    APPLIED.append("C8")


def _patch_gibbs() -> None:
    """C9: GibbsSampler must not resample atoms fixed by the evidence.

    ``Chain.step`` skips a variable only when it has a single value at all;
    ``_valueprobs`` marks impossible values only for variables that occur in a
    ground formula.  We compute the admissible values given the evidence for
    every variable and keep determined variables fixed.
    """
    import numpy
    from pracmln.mln.inference.gibbs import GibbsSampler

    chain = GibbsSampler.Chain
    if getattr(chain.step, "_robot_memory_patched", False):
        return

    def _valueprobs(self: GibbsSampler.Chain, var: MRFVariable, world: list[float | None]) -> numpy.ndarray:
        evidence = self.infer.mrf.evidence
        possible = {i for i, _ in var.itervalues(evidence)}
        sums = [0.0 if i in possible else None for i in range(var.valuecount())]
        for gf in self.infer.var2gf[var.idx]:
            for i, value in var.itervalues(evidence):
                if sums[i] is None:
                    continue
                truth = gf(var.setval(value, list(world)))
                if gf.ishard:
                    if truth == 0:
                        sums[i] = None
                else:
                    sums[i] += gf.weight * truth
        finite = [s for s in sums if s is not None]
        top = max(finite)
        expsums = numpy.array([numpy.exp(s - top) if s is not None else 0.0 for s in sums])
        return expsums / expsums.sum()

    def step(self: GibbsSampler.Chain) -> None:
        import random

        mrf = self.infer.mrf
        for var in mrf.variables:
            if var.valuecount(mrf.evidence) == 1:
                continue
            probs = self._valueprobs(var, self.state)
            values = list(var.values())
            r = random.uniform(0, 1)
            idx, acc = 0, probs[0]
            while r > acc and idx + 1 < len(probs):
                idx += 1
                acc += probs[idx]
            var.setval(values[idx], self.state)
        self.update(self.state)

    step._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    chain._valueprobs = _valueprobs
    chain.step = step
    APPLIED.append("C9")


def _patch_exist_copy() -> None:
    """C13: ``Exist.copy`` hands its formula to the copy instead of copying it.

    Every other node copies its children.  The shared formula ends up tied to
    whichever MLN copied it last, so after ``materialize`` the source MLN's
    quantified literals belong to the materialised copy.
    """
    from pracmln.logic.common import Logic
    from pracmln.mln.constants import inherit

    original = Logic.Exist.copy
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def copy(self: Formula, mln: Any = None, idx: Any = inherit) -> Formula:
        mln = self.mln if mln is None else mln
        formula = self.formula.copy(mln=mln, idx=None)
        return self.mln.logic.exist(list(self.vars), formula, mln=mln, idx=self.idx if idx is inherit else idx)

    copy._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    Logic.Exist.copy = copy
    APPLIED.append("C13")


def _patch_colorize() -> None:
    """C11: colored >= 2 changed ``stylize``; build the escape codes ourselves."""
    import colored
    from pracmln.mln import util

    original = util.colorize
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def colorize(message: str, format: tuple[str | None, str | None, bool], color: bool = False) -> str:
        if color is False:
            return message
        bg, fg, bold = format
        codes = []
        if bold:
            codes.append(colored.attr("bold"))
        if bg:
            codes.append(colored.bg(bg))
        if fg:
            codes.append(colored.fg(fg))
        if not codes:
            return message
        return "".join(codes) + message + colored.attr("reset")

    colorize._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    _replace_everywhere(original, colorize)
    APPLIED.append("C11")


def toulbar2_available() -> bool:
    """Return True when pracmln's WCSP solver binary can be executed."""
    from pracmln.wcsp import wcsp

    return wcsp.is_executable(wcsp._tb2path) is not None


def _patch_wcsp() -> None:
    """Make WCSPInference use a toulbar2 from PATH if pracmln's copy is missing.

    When there is none at all, it fails with a clear message before grounding.
    """
    import shutil

    from pracmln.mln.inference.wcspinfer import WCSPInference
    from pracmln.wcsp import wcsp

    if wcsp.is_executable(wcsp._tb2path) is None:
        found = shutil.which("toulbar2")
        if found:
            wcsp._tb2path = found
    original = WCSPInference.__init__
    if getattr(original, "_robot_memory_patched", False):
        return

    @functools.wraps(original)
    def __init__(self: WCSPInference, *args: Any, **kwargs: Any) -> None:  # noqa: N807 -- replaces the method
        if not toulbar2_available():
            raise RuntimeError(
                "WCSPInference needs the toulbar2 solver, which was not found "
                f"(looked for {wcsp._tb2path} and for toulbar2 on PATH). "
                "Reinstall pracmln with `make` (its build copies toulbar2 into "
                "pracmln's data folder) or install Debian's toulbar2 package."
            )
        original(self, *args, **kwargs)

    __init__._robot_memory_patched = True  # type: ignore[attr-defined]  # the stubs give functions no attributes
    WCSPInference.__init__ = __init__
    APPLIED.append("wcsp")


def _install_speedups() -> None:
    from . import speedups

    speedups.install()
    APPLIED.append("speedups")


@contextlib.contextmanager
def _stdout_with_buffer() -> Iterator[None]:
    """C12: give pracmln's import a ``sys.stdout`` with a ``buffer``.

    ``pracmln.wcsp`` binds ``sys.stdout.buffer`` as a default argument
    when it is imported, so importing pracmln fails where ``sys.stdout`` is a
    text stream without one (``io.StringIO``, an IDE's or a notebook's
    console) or None (no console).  Such a stream is swapped for the
    interpreter's own stdout, or a discarding one, while pracmln imports.
    """
    stream = sys.stdout
    if getattr(stream, "buffer", None) is not None:
        yield
        return
    original = sys.__stdout__
    sys.stdout = original if getattr(original, "buffer", None) is not None else io.TextIOWrapper(io.BytesIO())
    try:
        yield
    finally:
        sys.stdout = stream
    APPLIED.append("C12")


@contextlib.contextmanager
def _quiet_pracmln_import() -> Iterator[None]:
    """Keep pracmln's import silent about a missing toulbar2.

    pracmln logs a toulbar2 error at import when the solver is missing; we
    report that ourselves, on use.  The filter is on the root logger and its
    handlers only while pracmln imports.
    """
    import logging

    class _DropToulbarNotice(logging.Filter):
        def filter(self, record: logging.LogRecord) -> bool:
            return "toulbar2 was expected" not in record.getMessage()

    notice = _DropToulbarNotice()
    root = logging.getLogger()
    filtered = [root, *root.handlers]
    for target in filtered:
        target.addFilter(notice)
    try:
        yield
    finally:
        for target in filtered:
            target.removeFilter(notice)


def speedups_wanted() -> bool:
    """Return False when :data:`SPEEDUPS_VARIABLE` asks to keep pracmln's own hot spots."""
    return os.environ.get(SPEEDUPS_VARIABLE, "on").strip().lower() not in ("off", "0", "no", "false")


def apply(speedups: bool | None = None) -> None:
    """Apply every repair of :data:`REPAIRS` (idempotent); import pracmln's core on the way.

    ``speedups`` (default: :func:`speedups_wanted`) installs the speed-ups too.
    """
    if "C2" in APPLIED:
        return
    APPLIED.clear()
    _check_mpmath()
    import warnings

    with warnings.catch_warnings(), _stdout_with_buffer(), _quiet_pracmln_import():
        warnings.simplefilter("ignore", DeprecationWarning)
        _lazy_package()
    for name in FRONT_ENDS:  # imported before us: patch them now
        if name in sys.modules:
            _patch_front_end_sys(sys.modules[name])
    _patch_collections()
    _patch_hashing()
    _patch_parse_db()
    _patch_config_dump()
    _patch_mcsat()
    _patch_maxwalksat()
    _patch_gibbs()
    _patch_colorize()
    _patch_exist_copy()
    _patch_wcsp()
    if speedups_wanted() if speedups is None else speedups:
        _install_speedups()
