"""Maximum a-posteriori multinomial logistic regression with a Gaussian prior per column.

The fitted weight modes share this solver: :mod:`memory_builder.calibration`
(one prior variance for every slope) and :mod:`memory_builder.backoff` (a
variance per group of columns, learned by empirical Bayes).  A problem is a
set of distinct rows, each with a count, a class label and sparse feature
values; the last column is the intercept, which has no prior (the sum of the
intercepts over the classes is pinned to 0 instead: the likelihood does not
depend on it).  The objective, minimised::

    sum over rows i:  n_i (logsumexp_F eta_iF - eta_i,y_i)  +  sum_F,j alpha_j theta_Fj^2 / 2  +  (sum_F b_F)^2 / 2

with ``eta_iF = sum_j x_ij theta_Fj + b_F``.  It is strictly convex in every
direction the data or the prior identify, so the optimum is unique.

    >>> import numpy as np
    >>> problem = Problem({(0, 0): 1.0, (1, 0): 1.0}, counts=[3, 1], labels=[0, 1], classes=2, features=1)
    >>> theta = fit(problem, precision=np.zeros(1))  # no prior: the odds of the rows, 3 to 1
    >>> round(float(theta[0, 0] + theta[0, 1] - theta[1, 0] - theta[1, 1]), 6) == round(float(np.log(3)), 6)
    True
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

#: A fit stops when the gradient's norm is below this.
GRADIENT_TOLERANCE = 1e-9
#: Newton steps at most.
MAX_ITERATIONS = 100


class Problem:
    """The rows of one fit: ``entries[(row, column)] = x``, a count and a class label per row.

    The columns are ``0 .. features - 1``; the intercept column is added.
    """

    def __init__(
        self,
        entries: Mapping[tuple[int, int], float],
        counts: Sequence[float],
        labels: Sequence[int],
        classes: int,
        features: int,
    ) -> None:
        from scipy import sparse  # imported when a memory is fitted: the command line starts without it

        rows = len(counts)
        keys = list(entries) + [(i, features) for i in range(rows)]
        values = np.fromiter((*entries.values(), *([1.0] * rows)), float, len(keys))
        row_index = np.fromiter((i for i, _ in keys), int, len(keys))
        column_index = np.fromiter((j for _, j in keys), int, len(keys))
        self.x = sparse.csr_matrix((values, (row_index, column_index)), shape=(rows, features + 1))
        self.transposed = self.x.T.tocsr()
        self.counts = np.asarray(counts, float)
        self.labels = np.asarray(labels, int)
        self.shape = (classes, features + 1)

    def _prior(self, theta: np.ndarray, precision: np.ndarray) -> np.ndarray:
        """Return the gradient of the penalty: ``precision * theta`` for slopes, the intercepts' sum for intercepts."""
        out = theta * np.append(precision, 0.0)[None, :]
        out[:, -1] = theta[:, -1].sum()
        return out

    def probabilities(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Logits, class probabilities and log normalisers of every row."""
        logits = np.asarray(self.x @ theta.T)
        top = logits.max(axis=1, keepdims=True)
        lse = top[:, 0] + np.log(np.exp(logits - top).sum(axis=1))
        return logits, np.exp(logits - lse[:, None]), lse

    def value_and_gradient(self, flat: np.ndarray, precision: np.ndarray) -> tuple[float, np.ndarray]:
        """Return the objective at ``flat`` (the penalised negative log likelihood) and its gradient, flattened."""
        theta = flat.reshape(self.shape)
        logits, p, lse = self.probabilities(theta)
        rows = np.arange(len(self.labels))
        slopes = theta[:, :-1]
        penalty = float((precision[None, :] * slopes * slopes).sum()) + float(theta[:, -1].sum()) ** 2
        value = float(self.counts @ (lse - logits[rows, self.labels])) + 0.5 * penalty
        residual = p
        residual[rows, self.labels] -= 1.0
        gradient = np.asarray((self.transposed @ (residual * self.counts[:, None])).T) + self._prior(theta, precision)
        return value, gradient.ravel()

    def hessian(self, flat: np.ndarray, precision: np.ndarray):
        """Return the Hessian at ``flat`` and the inverse of its diagonal, as linear operators.

        The probabilities are computed once for all products.
        """
        from scipy.sparse import linalg

        _, p, _ = self.probabilities(flat.reshape(self.shape))
        weighted = p * self.counts[:, None]

        def product(vector: np.ndarray) -> np.ndarray:
            v = vector.reshape(self.shape)
            a = np.asarray(self.x @ v.T)
            b = weighted * a - weighted * (p * a).sum(axis=1, keepdims=True)
            return (np.asarray(self.transposed @ b).T + self._prior(v, precision)).ravel()

        diagonal = np.asarray((self.x.multiply(self.x).T @ (weighted * (1 - p))).T)
        diagonal[:, :-1] += precision[None, :]
        diagonal[:, -1] += 1.0
        size, inverse = flat.size, 1.0 / diagonal.ravel()
        return (
            linalg.LinearOperator((size, size), matvec=product),
            linalg.LinearOperator((size, size), matvec=lambda v: inverse * v),
        )

    def likelihood_blocks(self, theta: np.ndarray) -> np.ndarray:
        """Return the ``K x K`` block of the likelihood's Hessian that belongs to each feature column ``j``.

        That is ``sum_i n_i x_ij^2 (diag p_i - p_i p_i^T)``: the block-diagonal
        Laplace approximation empirical Bayes works with (:mod:`memory_builder.backoff`).
        """
        _, p, _ = self.probabilities(theta)
        classes = self.shape[0]
        squared = self.x[:, :-1].multiply(self.x[:, :-1]).T.tocsr()
        weighted = p * self.counts[:, None]
        diagonal = np.asarray(squared @ weighted)
        outer = np.asarray(squared @ (weighted[:, :, None] * p[:, None, :]).reshape(len(p), classes * classes))
        blocks = -outer.reshape(-1, classes, classes)
        index = np.arange(classes)
        blocks[:, index, index] += diagonal
        return blocks


def fit(
    problem: Problem, precision: np.ndarray, start: np.ndarray | None = None, tolerance: float = GRADIENT_TOLERANCE
) -> np.ndarray:
    """Return the MAP parameters ``(classes, features + 1)`` (intercepts last), from ``start`` (zeros by default).

    Damped Newton steps, each solved by
    conjugate gradients with the Hessian's diagonal as preconditioner, until
    the gradient's norm is below ``tolerance``; ArithmeticError if it never
    is.  Step halving uses the objective only while its decrease is above
    rounding: near the optimum, where a full Newton step is right, comparing
    sums over many rows is noise.
    """
    from scipy.sparse.linalg import cg

    x = np.zeros(problem.shape).ravel() if start is None else np.array(start, float).ravel()
    value, gradient = problem.value_and_gradient(x, precision)
    for _ in range(MAX_ITERATIONS):
        norm = float(np.linalg.norm(gradient))
        if norm <= tolerance:
            return x.reshape(problem.shape)
        hessian, diagonal = problem.hessian(x, precision)
        forcing = min(0.5, math.sqrt(norm))  # inexact Newton: exact enough to converge quadratically
        step, _ = cg(hessian, -gradient, rtol=forcing, atol=tolerance / 10, maxiter=10 * x.size, M=diagonal)
        noise = 1e-12 * max(1.0, abs(value))
        for _ in range(40):
            new_value, new_gradient = problem.value_and_gradient(x + step, precision)
            if new_value <= value + noise or np.linalg.norm(new_gradient) < norm:
                break
            step = step / 2
        x, value, gradient = x + step, new_value, new_gradient
    raise ArithmeticError("the logistic regression did not converge")
