"""The fit's objective: scaled residuals of every test, as a function of the parameters in [0, 1]."""

from __future__ import annotations

import math

import numpy as np

from ..materials import Material
from .forward import Q, STRAIN, Prediction, TestModel
from .spec import FitSpec

#: scaled residual given to a point the model cannot reach (a run that failed or stopped early)
PENALTY = 10.0
#: forward-difference step in the unit coordinates, well above the solver's relative error (1e-8)
JACOBIAN_STEP = 1e-4


class Objective:
    """Residuals r(z) with z in [0, 1]^n, one block per test.

    A point's residual is (model - measured) / scale * sqrt(weight / (n W)), where the
    scale is the test's largest |q| for q and its strain range for axial strain, and W
    the sum of the tests' weights: so each test weighs as its `weight` says, whatever
    its number of points and units, and only the weights' ratios matter (scaling every
    weight, or a single test's, leaves the objective and the optimum as they are).
    """

    def __init__(self, spec: FitSpec, accuracy: str | None = None):
        from dataclasses import replace

        from ..protocol import SolverSettings

        self.spec = spec
        tests = spec.tests
        if accuracy is not None:
            # A looser solver for the search; never tighter than the protocol asks for.
            coarse = SolverSettings.preset(accuracy)
            tests = tuple(
                replace(t, protocol=t.protocol.with_solver(coarse)) if t.protocol.solver.rtol < coarse.rtol else t for t in tests
            )
        self.models = [TestModel(t) for t in tests]
        self.materials = [t.protocol.material for t in spec.tests]
        self.scales = []
        for m in self.models:
            s_q = float(np.max(np.abs(m.q))) if m.q is not None and m.q.size else 1.0
            s_e = float(np.ptp(m.strain)) if m.strain is not None and m.strain.size else 1.0
            self.scales.append({Q: s_q if s_q > 0 else 1.0, STRAIN: s_e if s_e > 0 else 1e-4})
        total = sum(t.weight for t in spec.tests)
        self.point_weight = [math.sqrt(t.weight / total / m.n) for t, m in zip(spec.tests, self.models)]
        self.evaluations = 0
        self._last: tuple[bytes, np.ndarray] | None = None

    @property
    def forward_runs(self) -> int:
        return sum(m.runs for m in self.models)

    def values(self, z: np.ndarray) -> dict[str, float]:
        return {p.name: p.from_unit(zi) for p, zi in zip(self.spec.parameters, z)}

    def materials_at(self, z: np.ndarray) -> list[Material]:
        values = self.values(z)
        return [m.with_values(**values) for m in self.materials]

    def predictions(self, z: np.ndarray, viscous_share: bool = False) -> list[Prediction]:
        return [preds[0] for preds in self.predictions_many([z], viscous_share)]

    def predictions_many(self, zs: list[np.ndarray], viscous_share: bool = False) -> list[list[Prediction]]:
        """Per test, the predictions at every z: each test's runs for all z solved together."""
        self.evaluations += len(zs)
        materials = [self.materials_at(z) for z in zs]
        return [model.predict_many([m[t] for m in materials], viscous_share) for t, model in enumerate(self.models)]

    def residuals_many(self, zs: list[np.ndarray]) -> list[np.ndarray]:
        """residuals at several points, their forward runs together."""
        per_test = self.predictions_many(zs)
        return [self.scaled([preds[j] for preds in per_test]) for j in range(len(zs))]

    def residuals(self, z: np.ndarray) -> np.ndarray:
        z = np.asarray(z, dtype=float)
        key = z.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        r = self.scaled(self.predictions(z))
        self._last = (key, r)
        return r

    def scaled(self, predictions: list[Prediction]) -> np.ndarray:
        blocks = []
        for model, pred, scale, w in zip(self.models, predictions, self.scales, self.point_weight):
            measured = model.measured(pred.quantity)
            s = np.where(pred.quantity == Q, scale[Q], scale[STRAIN])
            r = (pred.value - measured) / s
            r = np.where(np.isfinite(pred.value), r, PENALTY)
            r = np.where(pred.compared | ~np.isfinite(pred.value), r, 0.0)
            blocks.append(w * r)
        return np.concatenate(blocks)

    def jacobian(self, z: np.ndarray, columns: list[int] | None = None) -> np.ndarray:
        """Forward differences of the residuals, in the unit coordinates; `columns` picks the parameters (all by default)."""
        z = np.asarray(z, dtype=float)
        picked = list(range(z.size)) if columns is None else list(columns)
        r0 = self.residuals(z)
        J = np.empty((r0.size, len(picked)))
        steps = np.where(z + JACOBIAN_STEP <= 1.0, JACOBIAN_STEP, -JACOBIAN_STEP)
        shifted = [z + np.eye(z.size)[j] * steps[j] for j in picked]
        # The shifted parameter sets run as one batch.
        for k, r in enumerate(self.residuals_many(shifted)):
            J[:, k] = (r - r0) / steps[picked[k]]
        return J

    def outlier_scale(self) -> np.ndarray:
        """Per residual: the scaled size where a robust loss starts to discount a point."""
        frac = self.spec.options.outlier_scale
        return np.concatenate([np.full(m.n, frac * w) for m, w in zip(self.models, self.point_weight)])

    def loss(self):
        """The loss for scipy.optimize.least_squares: 'linear', or a callable robust loss with per-test scales."""
        name = self.spec.options.loss
        if name == "linear":
            return "linear"
        c2 = self.outlier_scale() ** 2

        def rho(z):
            u = z / c2
            r0, r1, r2 = _RHO[name](u)
            return np.vstack([c2 * r0, r1, r2 / c2])

        return rho

    def cost(self, z: np.ndarray) -> float:
        """0.5 * sum rho(r^2): the quantity least_squares minimises."""
        return self.cost_of(self.residuals(z))

    def cost_of(self, r: np.ndarray) -> float:
        """The cost of given residuals."""
        if self.spec.options.loss == "linear":
            return 0.5 * float(r @ r)
        c2 = self.outlier_scale() ** 2
        return 0.5 * float(np.sum(c2 * _RHO[self.spec.options.loss](r * r / c2)[0]))


def _soft_l1(u):
    t = 1.0 + u
    return 2.0 * (np.sqrt(t) - 1.0), t**-0.5, -0.5 * t**-1.5


def _huber(u):
    small = u <= 1.0
    su = np.sqrt(np.maximum(u, 1e-300))
    return np.where(small, u, 2.0 * su - 1.0), np.where(small, 1.0, 1.0 / su), np.where(small, 0.0, -0.5 / (su * u))


def _cauchy(u):
    t = 1.0 + u
    return np.log1p(u), 1.0 / t, -1.0 / (t * t)


_RHO = {"soft_l1": _soft_l1, "huber": _huber, "cauchy": _cauchy}
