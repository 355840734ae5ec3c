"""How a memory weighs its task MLN: one strategy per weight mode.

* :class:`ClosedForm` -- the thesis's ``w = c + ln(count)`` (section 4.3,
  :mod:`memory_builder.weights`); the task-less MLN is always weighed so;
* :class:`Calibrated` -- a regression on the property pairs with one prior
  (:mod:`memory_builder.calibration`, docs/calibrated-weights.md);
* :class:`Backoff` -- a regression on every level of the designator with a
  prior per group, numbers binned (:mod:`memory_builder.backoff`,
  docs/success-estimates.md); a new memory's default.

A strategy holds no state: the fitted parameters live in the memory
(:class:`~memory_builder.memory.Memory`), which is their source of truth and
what memory.json stores.  Each strategy fits them, gives an MLN view's
formulas with their weights (:mod:`memory_builder.mln_views`), and names its
rule in the MLN file's header.

    >>> STRATEGIES["backoff"].fitted, CLOSED.rule(None, 20.0)
    (True, 'c + ln(count) with c = 20')
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from . import backoff, binning, calibration, memory_schema
from .memory_state import MemoryState, WeighedView
from .weights import ClosedFormWeights

CLOSED_FORM, CALIBRATED, BACKOFF = memory_schema.WEIGHT_MODES


class ClosedForm:
    """Thesis 4.3: every formula ``c + ln(count)``; nothing to fit."""

    name = CLOSED_FORM
    fitted = False

    def fit(self, memory: MemoryState, stale: set | None) -> None:
        """Fit the parameters of the goals in ``stale`` (None: all); the closed form has none."""

    def formulas(self, view: WeighedView) -> Iterable:
        """Return the formula keys of ``view``'s MLN, without computing weights."""
        return view.counts().keys()

    def formula_weights(self, view: WeighedView, constant: float) -> Mapping:
        """Return the weight of every formula key of ``view``'s MLN (computed when looked up, here)."""
        return ClosedFormWeights(view.counts(), constant)

    def rule(self, memory: MemoryState | None, constant: float) -> str:
        """Return the weight rule as the MLN file's header names it."""
        return f"c + ln(count) with c = {constant:g}"

    def forget(self, memory: MemoryState) -> None:
        """Drop the parameters of the modes this one is not (when the memory switches to it)."""
        memory.parameters = {}
        memory.backoff, memory.bins = backoff.Parameters(), binning.Bins()


class Calibrated(ClosedForm):
    """A regression on the property pairs, one prior for all (:mod:`calibration`)."""

    name = CALIBRATED
    fitted = True

    def fit(self, memory: MemoryState, stale: set | None) -> None:
        """Refit the calibrated parameters of the goals in ``stale`` (None: all)."""
        memory.parameters = calibration.fit(memory.examples, memory.prior_variance, memory.parameters, stale)

    def formulas(self, view: WeighedView) -> Iterable:
        """Return the formula keys of ``view``'s MLN: those of the fitted parameters."""
        view.memory.fit()
        return view.memory.parameters.keys()

    def formula_weights(self, view: WeighedView, constant: float) -> Mapping:
        """Return the calibrated weight of every formula of ``view``'s MLN, fitting first."""
        view.memory.fit()
        return calibration.weights(view.memory.parameters, view.memory.task_counts, constant)

    def rule(self, memory: MemoryState | None, constant: float) -> str:
        """Return the calibrated weight rule, with its constant and prior variance."""
        assert memory is not None
        return (
            f"calibrated, c + ln(count of the property pair) + theta with c = {constant:g}, "
            f"prior variance {memory.prior_variance:g} (docs/calibrated-weights.md)"
        )

    def forget(self, memory: MemoryState) -> None:
        """Drop the back-off parameters and bins (when the memory switches to calibrated weights)."""
        memory.backoff, memory.bins = backoff.Parameters(), binning.Bins()


class Backoff(ClosedForm):
    """Every level of the designator, a prior per group, numbers binned (:mod:`backoff`)."""

    name = BACKOFF
    fitted = True

    def fit(self, memory: MemoryState, stale: set | None) -> None:
        """Re-derive the numeric bins from all task examples, then refit the goals that need it.

        Those are the goals in ``stale`` and those with a key whose bins moved.
        """
        bins = binning.derive(backoff.observations(memory.examples))
        if bins != memory.bins:
            moved = {k for k in {*bins.cuts, *memory.bins.cuts} if bins.cuts.get(k) != memory.bins.cuts.get(k)}
            stale = None if stale is None else stale | backoff.goals_with_keys(memory.examples, moved)
            memory.bins = bins
            memory.forget_derived()
        memory.backoff = backoff.fit(memory.examples, memory.bins, memory.backoff, stale)

    def formulas(self, view: WeighedView) -> Iterable:
        """Return the formula keys of ``view``'s MLN: those of its (fitted) weights."""
        return view.formula_weights().keys()

    def formula_weights(self, view: WeighedView, constant: float) -> Mapping:
        """Return the back-off weight of every formula of ``view``'s MLN, fitting first."""
        counts = view.counts()  # fits first
        return backoff.formulas(view.memory.backoff, counts, constant)

    def rule(self, memory: MemoryState | None, constant: float) -> str:
        """Return the back-off weight rule, with its constant."""
        return (
            f"back-off, the closed form's success weight (c = {constant:g}) + theta relative to success "
            "(docs/success-estimates.md)"
        )

    def forget(self, memory: MemoryState) -> None:
        """Drop the calibrated parameters (when the memory switches to back-off weights)."""
        memory.parameters = {}


CLOSED = ClosedForm()
#: The strategy of each weight mode.
STRATEGIES: dict[str, ClosedForm] = {s.name: s for s in (CLOSED, Calibrated(), Backoff())}
