"""What `triaxlab laws` prints: the registered laws, each with its parameters, units and meaning."""

from __future__ import annotations

from . import builtin_laws  # noqa: F401  (registers the shipped laws of their own files)
from .laws import LAWS, ConstitutiveLaw
from .materials import FIELDS
from .suggest import did_you_mean
from .errors import InputError
from . import units


def law_named(name: str) -> ConstitutiveLaw:
    """A registered law by its name, with the closest one suggested where there is none of that name."""
    if name not in LAWS:
        raise InputError(f"unknown law {name!r}{did_you_mean(name, LAWS)}; the laws are {', '.join(LAWS)}", file="<command line>")
    return LAWS[name]


def list_lines() -> list[str]:
    """One line a law: its name and what it is."""
    return [f"{law.name:<18} {law.summary or type(law).__doc__ or ''}".rstrip() for law in LAWS.values()]


def law_lines(law: ConstitutiveLaw) -> list[str]:
    """A law's description: what it is, its version, the parameters it reads (with units and meaning), its own
    parameters (with ranges and defaults), the datasets it adds and the internal state it carries."""
    lines = [f"{law.name} (version {law.version}): {law.summary}".rstrip(": "), f"  rate-dependent: {'yes' if law.rate_dependent else 'no'}"]
    own = {q.name: q for q in law.own_parameters}
    lines.append("  parameters:")
    for name in law.parameters:
        if name in own:
            continue
        field = "void_ratio (or e_min, e_max, relative_density)" if name == "void_ratio" else name
        dim, _, meaning = FIELDS.get(name, (None, False, ""))
        unit = units.SI_UNIT.get(dim, "1") if dim is not None else ""
        lines.append(f"    {field:<22} [{unit}]  {meaning}" if unit else f"    {field:<22} {meaning}")
    if own:
        lines.append("  its own parameters:")
        for q in own.values():
            unit = "strain, e.g. 0.1 %" if q.shown == "%" else units.SI_UNIT.get(q.dimension, "1")
            rng = f"above {q.text(q.low)}" + ("" if q.high == float("inf") else f", below {q.text(q.high)}")
            default = "required" if q.default is None else f"default {q.text(q.default)}"
            lines.append(f"    {q.name:<20} [{unit}]  {q.meaning}; {rng}; {default}")
    extra = law.datasets + law.state
    if extra:
        lines.append("  datasets it adds to a result:")
        lines += [f"    {d.name:<24} [{d.unit}]  {d.meaning}" for d in law.datasets]
        lines += [f"    {d.name:<24} [{d.unit}]  {d.meaning} (internal state)" for d in law.state]
    return lines
