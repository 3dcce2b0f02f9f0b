"""Units: what lab people write is read, bare numbers are refused, and a near miss gets a suggestion."""

import pytest

from triaxlab import units


@pytest.mark.parametrize(
    "text,si",
    [
        ("50 kpa", 50e3), ("50 KPA", 50e3), ("100 kN/m^2", 100e3), ("100 kN/m²", 100e3), ("1 psi", 6894.757293168),
        ("2 ksf", 95760.51796), ("1 MPa", 1e6), ("3 bar", 3e5),
    ],
)
def test_pressures(text, si):
    assert units.to_si(text, units.PRESSURE) == pytest.approx(si, rel=1e-12)


@pytest.mark.parametrize("text,si", [("24 hours", 86400.0), ("1 hr", 3600.0), ("30 minutes", 1800.0), ("2 days", 172800.0), ("5 seconds", 5.0)])
def test_times_in_words(text, si):
    assert units.to_si(text, units.TIME) == pytest.approx(si)


def test_rates_in_words_equal_symbols():
    assert units.to_si("0.1 percent/min", units.RATE) == pytest.approx(units.to_si("0.1 %/min", units.RATE))
    assert units.to_si("0.1 percent / min", units.RATE) == pytest.approx(0.001 / 60)


def test_bare_numbers_refused_for_dimensions_except_zero():
    with pytest.raises(units.UnitError, match="'100 kPa'"):
        units.to_si(100, units.PRESSURE)
    with pytest.raises(units.UnitError, match="'0.2 mm'"):
        units.to_si(0.2, units.LENGTH)
    with pytest.raises(units.UnitError, match="'0.1 %/min'"):
        units.to_si(0.1, units.RATE)
    assert units.to_si(0, units.PRESSURE) == 0.0
    assert units.to_si(2.3, units.DIMENSIONLESS) == 2.3
    assert units.to_si(units.SI(5.0), units.PRESSURE) == 5.0


def test_case_matters_where_it_can_mislead():
    assert units.to_si("1 m", units.LENGTH) == 1.0
    with pytest.raises(units.UnitError):
        units.to_si("1 M", units.LENGTH)


@pytest.mark.parametrize("text,hint", [("5 kPaa", "kPa"), ("5 kpaa", "kPa"), ("2 hourz", "hour"), ("1 psii", "psi")])
def test_suggestions(text, hint):
    with pytest.raises(units.UnitError, match=f"did you mean '{hint}"):
        units.parse_quantity(text)


def test_infinite_values_refused():
    with pytest.raises(units.UnitError, match="finite"):
        units.parse_quantity("1e400 kPa")
    with pytest.raises(units.UnitError, match="finite"):
        units.parse_quantity(float("inf"))
