"""How a protocol is solved and sampled: the solver's tolerances and the output's spacing."""

from __future__ import annotations

from dataclasses import dataclass

#: how creep at constant q can be solved (solver.creep)
CREEP_METHODS = ("quadrature", "stepping", "exact")
ACCURACY_PRESETS: dict[str, dict[str, float]] = {
    "fast": {"rtol": 1e-5, "atol": 1e-11},
    "default": {"rtol": 1e-8, "atol": 1e-14},
    "high": {"rtol": 1e-10, "atol": 1e-16},
    "reference": {"rtol": 1e-12, "atol": 1e-18},
}


@dataclass(frozen=True)
class SolverSettings:
    accuracy: str = "default"
    rtol: float = ACCURACY_PRESETS["default"]["rtol"]
    atol: float = ACCURACY_PRESETS["default"]["atol"]
    #: how creep at constant q is solved: "quadrature" (vectorised Gauss-Legendre, the default),
    #: "stepping" (the Rosenbrock method, as every other stress-controlled stage) or "exact"
    #: (adaptive scalar quadrature, the reference route)
    creep: str = "quadrature"

    @classmethod
    def preset(cls, name: str) -> "SolverSettings":
        return cls(name, **ACCURACY_PRESETS[name], creep="exact" if name == "reference" else "quadrature")

    @property
    def exact_creep(self) -> bool:
        return self.creep == "exact"




@dataclass(frozen=True)
class OutputSettings:
    max_interval: float | None = None  # s
    max_strain_interval: float = 2e-4  # axial strain between samples under strain control
    points_per_decade: int = 20
    max_samples: int = 2_000_000  # per stage (limits.samples)
