"""The numbers a law's equations need (SI), one case's or many cases' stacked: ModelParameters."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .kinematics import SQRT3


@dataclass(frozen=True)
class ModelParameters:
    """The numbers the equations need, all SI. Built from a Material by `Material.model()`."""

    void_ratio: float
    d50: float
    particle_density: float
    M: float
    A0: float
    gamma_r1: float
    gamma_r2: float
    m0: float
    m1: float
    p_ref: float
    mu1: float
    I0: float
    viscous: bool = True
    cap_quasi_static: bool = True
    #: the fields that are arrays indexed by case (stack_parameters)
    varying: tuple[str, ...] = ()
    #: the law's own parameters beyond the paper's, as (name, value) pairs (read as attributes: par.gamma_d)
    own: tuple[tuple[str, object], ...] = ()

    def __getattr__(self, name: str):
        # Only for names that are not fields: a law's own parameter.
        for key, value in object.__getattribute__(self, "own"):
            if key == name:
                return value
        raise AttributeError(name)

    @property
    def stiffness_scale(self) -> float:
        """p_a / (1+e)^3 of Eq. (9)."""
        c = 1.0 + self.void_ratio
        return self.p_ref / (c * c * c)

    @property
    def mu_s(self) -> float:
        return self.M / SQRT3

    def with_options(self, **changes) -> "ModelParameters":
        from dataclasses import replace

        return replace(self, **changes)


#: the fields that vary from case to case in a batch (the numbers); the switches must be shared
NUMERIC_FIELDS = tuple(f.name for f in fields(ModelParameters) if f.type == "float")


def stack_parameters(pars: "list[ModelParameters]") -> ModelParameters:
    """Many cases' parameters as one ModelParameters whose varying fields are arrays indexed by case.

    Every function here broadcasts over them, so one call evaluates the model for
    all cases at once (with `parameters_at` spreading them over the samples). A
    field shared by all cases stays a float: one case computes exactly as alone.
    """
    first = pars[0]
    if any(p.viscous != first.viscous or p.cap_quasi_static != first.cap_quasi_static for p in pars):
        raise ValueError("cases stacked together must share the model's switches (viscous, cap_quasi_static)")
    values = {}
    for name in NUMERIC_FIELDS:
        column = [getattr(p, name) for p in pars]
        values[name] = column[0] if all(v == column[0] for v in column) else np.array(column, dtype=float)
    varying = tuple(name for name in NUMERIC_FIELDS if isinstance(values[name], np.ndarray))
    own = []
    for name, _ in first.own:
        column = [getattr(p, name) for p in pars]
        own.append((name, column[0] if all(v == column[0] for v in column) else np.array(column, dtype=float)))
    varying += tuple(name for name, v in own if isinstance(v, np.ndarray))
    return ModelParameters(**values, viscous=first.viscous, cap_quasi_static=first.cap_quasi_static, varying=varying, own=tuple(own))


def parameters_at(par: ModelParameters, owner) -> ModelParameters:
    """Stacked parameters picked per sample (owner[i] is sample i's case), shaped like owner."""
    if not par.varying:
        return par
    from dataclasses import replace

    own = tuple((name, v[owner] if name in par.varying else v) for name, v in par.own)
    return replace(par, **{name: getattr(par, name)[owner] for name in par.varying if name in NUMERIC_FIELDS}, own=own)
