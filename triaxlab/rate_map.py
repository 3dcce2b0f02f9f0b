"""Fig. 4 of the paper as a computation: q^v / q^s_c over strain rate and p', and against I.

q^s_c = M p' is the critical quasi-static stress. With mu_m given,
q^v / q^s_c = sqrt(3) (mu1 - mu_m) r(I) / M, so p' enters only through I. This is
pure vectorised evaluation, with no ODE.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .model import SQRT3, ModelParameters, inertial_number, rate_fraction

DEFAULT_PRESSURES = (100.0, 500.0, 1e3, 10e3, 50e3, 100e3, 1e6)  # Pa


@dataclass
class RateMap:
    pressures: np.ndarray  # Pa, shape (P,)
    rates: np.ndarray  # 1/s, shape (R,)
    mobilized: float  # mu_m
    ratio: np.ndarray  # q^v / q^s_c, shape (P, R)
    inertial: np.ndarray  # I, shape (P, R)

    def threshold_rate(self, level: float) -> np.ndarray:
        """For each p', the strain rate at which q^v / q^s_c reaches `level` (log-interpolated)."""
        out = np.full(self.pressures.size, np.nan)
        for i, row in enumerate(self.ratio):
            above = np.nonzero(row >= level)[0]
            if above.size == 0:
                continue
            k = int(above[0])
            if k == 0:
                out[i] = self.rates[0]
                continue
            x0, x1 = np.log10(self.rates[k - 1]), np.log10(self.rates[k])
            y0, y1 = np.log10(row[k - 1]), np.log10(row[k])
            out[i] = 10 ** (x0 + (np.log10(level) - y0) * (x1 - x0) / (y1 - y0))
        return out


def threshold_rates(par: ModelParameters, pressures, level: float, mobilized: float = 0.0) -> np.ndarray:
    """For each p', the strain rate at which q^v / q^s_c reaches `level`, solved exactly (not read off a grid).

    The ratio rises monotonically with the rate, so bisection in log rate converges;
    NaN where it never reaches the level (below the collisional limit).
    """
    p = np.asarray(pressures, dtype=float)
    lo = np.full(p.shape, -20.0)
    hi = np.full(p.shape, 6.0)

    def ratio(log_rate):
        return SQRT3 * (par.mu1 - mobilized) * rate_fraction(par, 10.0**log_rate, p) / par.M

    reachable = ratio(hi) >= level
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        above = ratio(mid) >= level
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    return np.where(reachable, 10.0 ** hi, np.nan)


def rate_map(par: ModelParameters, pressures, rates, mobilized: float = 0.0) -> RateMap:
    p = np.asarray(pressures, dtype=float)[:, None]
    rate = np.asarray(rates, dtype=float)[None, :]
    r = rate_fraction(par, rate, p)
    ratio = SQRT3 * (par.mu1 - mobilized) * r / par.M
    return RateMap(p[:, 0], rate[0], mobilized, ratio, inertial_number(par, rate, p))


def write_map(result: RateMap, path, material_name: str, overwrite: bool = False) -> None:
    from pathlib import Path

    from .version import VERSION as __version__
    from .atomic import atomic_hdf5
    from .result import check_destination

    dest = Path(path)
    check_destination(dest, overwrite)
    with atomic_hdf5(dest, overwrite=overwrite) as f:
        pr = f.create_dataset("pressure", data=result.pressures)
        pr.make_scale("pressure")
        pr.attrs.update(units="Pa", long_name="mean effective stress p'")
        ra = f.create_dataset("strain_rate", data=result.rates)
        ra.make_scale("strain_rate")
        ra.attrs.update(units="1/s", long_name="shear strain rate")
        for name, data, unit, long_name in (
            ("viscous_ratio", result.ratio, "1", "q^v / q^s_c with q^s_c = M p'"),
            ("inertial_number", result.inertial, "1", "inertial number I"),
        ):
            ds = f.create_dataset(name, data=data)
            ds.attrs.update(units=unit, long_name=long_name)
            ds.dims[0].attach_scale(pr)
            ds.dims[1].attach_scale(ra)
        f.attrs.update(material=material_name, mobilized_friction=result.mobilized, triaxlab_version=__version__)


def plot_map(result: RateMap, stem, material_name: str, pdf: bool = False, overwrite: bool = False) -> list:
    from .plot import pyplot, save

    plt = pyplot()
    fig, (ax_a, ax_b) = plt.subplots(1, 2, figsize=(11, 4.4))
    for i, p in enumerate(result.pressures):
        label = f"p' = {p / 1e3:g} kPa"
        ax_a.loglog(result.rates, result.ratio[i], label=label)
        ax_b.loglog(result.inertial[i], result.ratio[i], label=label)
    for ax in (ax_a, ax_b):
        ax.axhline(0.01, color="0.5", ls="--", lw=0.8)
        ax.set_ylabel("$q^v / q^s_c$")
        ax.grid(alpha=0.3, which="both")
    ax_a.set_xlabel("shear strain rate $\\dot\\gamma$ (1/s)")
    ax_b.set_xlabel("inertial number I")
    ax_a.set_title(f"(a) {material_name}, $\\mu_m$ = {result.mobilized:g}")
    ax_b.set_title("(b) against the inertial number")
    ax_a.legend(fontsize=8)
    return save(fig, stem, pdf, overwrite=overwrite)


#: the rates the summary table reports the ratio at, 1/s
SUMMARY_RATES = (1e-5, 1e-3)
#: the level the summary table reports the threshold rate of
SUMMARY_LEVEL = 0.01


def pressures_from_text(text: str | None, option: str = "--pressures") -> list[float]:
    """p' values from a comma-separated list with units ('0.1 kPa, 50 kPa, 1 MPa'); the defaults for None."""
    from . import units
    from .errors import InputError

    if text is None:
        return list(DEFAULT_PRESSURES)
    try:
        values = [units.to_si(v.strip(), units.PRESSURE) for v in text.split(",") if v.strip()]
    except units.UnitError as exc:
        raise InputError(str(exc), file=option) from None
    if not values or any(p <= 0 for p in values):
        raise InputError("pressures must be positive, e.g. '0.1 kPa, 50 kPa, 1 MPa'", file=option)
    return values


def rates_from_text(text: str | None, option: str = "--rates") -> np.ndarray:
    """A log range of shear strain rates from 'LOW, HIGH, N' ('1e-8 1/s, 1 1/s, 200'); 1e-8 to 1 1/s for None."""
    from . import units
    from .errors import InputError

    if text is None:
        return np.logspace(-8, 0, 200)
    parts = [x.strip() for x in text.split(",")]
    if len(parts) != 3:
        raise InputError("expected 'LOW, HIGH, N', for example '1e-8 1/s, 1 1/s, 200'", file=option)
    try:
        lo, hi = (units.to_si(x, units.RATE) for x in parts[:2])
        n = int(parts[2])
    except units.UnitError as exc:
        raise InputError(str(exc), file=option) from None
    except ValueError:
        raise InputError(f"N must be a whole number, got {parts[2]!r}", file=option) from None
    if not (0 < lo < hi) or not 2 <= n <= 100_000:
        raise InputError("expected 0 < LOW < HIGH and 2 <= N <= 100000", file=option)
    return np.logspace(np.log10(lo), np.log10(hi), n)


def summary_lines(result: RateMap, name: str) -> list[str]:
    """The map as a table: per p', the rate at which q^v/q^s_c reaches 1 %, and the ratio at two rates."""
    thresholds = result.threshold_rate(SUMMARY_LEVEL)
    lines = [
        f"{name}: q^v/q^s_c (q^s_c = M p'), mu_m = {result.mobilized:g}",
        f"{'p_prime':>12}  {'1 % reached at':>16}  " + "  ".join(f"{'ratio at ' + _rate_text(x):>18}" for x in SUMMARY_RATES),
    ]
    log_rates = np.log10(result.rates)
    for i, p in enumerate(result.pressures):
        at = [float(np.interp(np.log10(x), log_rates, result.ratio[i])) for x in SUMMARY_RATES]
        th = f"{thresholds[i]:.3g} 1/s" if np.isfinite(thresholds[i]) else "not reached"
        lines.append(f"{p / 1e3:>8.4g} kPa  {th:>16}  " + "  ".join(f"{a * 100:>16.3g} %" for a in at))
    return lines


def _rate_text(rate: float) -> str:
    mantissa, exponent = f"{rate:.0e}".split("e")
    return f"{mantissa}e{int(exponent)} 1/s"
