"""Material parameters: loading, units, physical checks and derived values."""

from __future__ import annotations

import os
import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from . import units
from .errors import InputError
from .resources import shipped_dir
from .model import NUMERIC_FIELDS, SQRT3, ModelParameters, small_strain_modulus
from .yamlsource import Document, load_file
from .suggest import closest, did_you_mean


#: field -> (dimension, required, description)
FIELDS: dict[str, tuple[units.Dimension | None, bool, str]] = {
    "e_min": (units.DIMENSIONLESS, True, "minimum void ratio"),
    "e_max": (units.DIMENSIONLESS, True, "maximum void ratio"),
    "relative_density": (units.DIMENSIONLESS, True, "relative density Dr"),
    "void_ratio": (units.DIMENSIONLESS, False, "void ratio e; replaces e_min, e_max and Dr when given"),
    "d50": (units.LENGTH, False, "mean particle diameter d"),
    "particle_density": (units.DENSITY, False, "particle density rho_s"),
    "M": (units.DIMENSIONLESS, True, "critical stress ratio"),
    "A0": (units.DIMENSIONLESS, True, "stiffness constant of Eq. (10)"),
    "gamma_r1": (units.DIMENSIONLESS, True, "reference strain of Eq. (11)"),
    "gamma_r2": (units.DIMENSIONLESS, False, "reference strain of Eq. (10); Eq. (12) when omitted"),
    "m0": (units.DIMENSIONLESS, True, "small-strain pressure exponent"),
    "m1": (units.DIMENSIONLESS, True, "large-strain pressure exponent"),
    "p_ref": (units.PRESSURE, True, "reference pressure p_a"),
    "mu1": (units.DIMENSIONLESS, False, "upper-limit friction coefficient"),
    "I0": (units.DIMENSIONLESS, False, "inertial-number constant, as printed"),
    "I0_pressure_unit": (None, False, "unit p' had in Eq. (4) when I0 was fitted: Pa or kPa"),
}
TEXT_FIELDS = {"name", "description", "source"}
#: fields only the viscous part reads: a material without them runs under a law that does not read them
#: (rate_independent), and a protocol under a law that does is refused with the field to add
LAW_ONLY_FIELDS = ("d50", "particle_density", "mu1", "I0")
#: a sand known only by its void ratio needs none of these
DENSITY_FIELDS = ("e_min", "e_max", "relative_density")
I0_UNITS = {"Pa": 1.0, "kPa": 1e3}
#: the paper's parameters a material gives values to: the equations' numbers, less the void ratio that follows from the density
PARAMETER_FIELDS = frozenset(NUMERIC_FIELDS) - {"void_ratio"}
EQ12_TOLERANCE = 0.02


@dataclass(frozen=True)
class Material:
    """A sand: how dense it is, and the values it gives the laws' parameters.

    The values are one mapping, `values` (SI; I0 as printed, with I0_pressure_unit),
    so a parameter is declared once, on ModelParameters or on its law, and a
    material reads it as an attribute (`material.M`), NaN where it gives none.
    """

    name: str
    e_min: float | None
    e_max: float | None
    relative_density: float | None
    #: (name, value) of every parameter the material gives, sorted by name: the paper's and a law's own
    values: tuple[tuple[str, float], ...] = ()
    I0_pressure_unit: str = "Pa"
    #: the void ratio given directly; None when it follows from e_min, e_max and Dr
    void_ratio_given: float | None = None
    gamma_r2_derived: bool = False
    description: str = ""
    source: Any = None
    warnings: tuple[str, ...] = field(default=(), compare=False)
    file: str = ""  # the material file it was read from, if any
    file_sha256: str = ""

    def __post_init__(self) -> None:
        # Each value an attribute of its own: read as quickly as a field (the fit reads them thousands of times).
        for key, value in self.values:
            object.__setattr__(self, key, value)
        object.__setattr__(self, "_law_values", tuple((k, v) for k, v in self.values if k not in PARAMETER_FIELDS))

    def __getattr__(self, name: str) -> float:
        # Only for names that are neither fields nor given values: a parameter the material does not give.
        if name in PARAMETER_FIELDS:
            return math.nan
        raise AttributeError(f"a material has no field '{name}'")

    @property
    def law_values(self) -> tuple[tuple[str, float], ...]:
        """The values of a law's own parameters (those beyond the paper's)."""
        return self._law_values

    def missing_for(self, law) -> list[str]:
        """The fields a law reads that this material does not give (each with its meaning)."""
        return [f"{k} ({FIELDS[k][2]})" for k in LAW_ONLY_FIELDS if k in law.parameters and math.isnan(getattr(self, k))]

    def law_values_for(self, law) -> tuple[tuple[str, float], ...]:
        """The law's own parameters for this material: its value, or the law's default."""
        given = dict(self.law_values)
        return tuple((q.name, given[q.name] if q.name in given else q.default) for q in law.own_parameters)

    @property
    def void_ratio(self) -> float:
        if self.void_ratio_given is not None:
            return self.void_ratio_given
        return self.e_max - self.relative_density * (self.e_max - self.e_min)

    def with_values(self, **values: float) -> "Material":
        """The same material with some fields replaced (SI), gamma_r2 re-derived by Eq. (12) if it was derived.

        A fast path for calibration, which changes a few fields thousands of times:
        the caller guarantees the values are within the physical ranges.
        """
        from dataclasses import replace

        changes: dict[str, Any] = {}
        if "void_ratio" in values:
            changes["void_ratio_given"] = values.pop("void_ratio")
        if "gamma_r2" in values:
            changes["gamma_r2_derived"] = False
        for name in _MATERIAL_FIELDS & set(values):
            changes[name] = values.pop(name)
        merged = dict(self.values) | values
        changed = replace(self, **changes)
        if self.gamma_r2_derived and "gamma_r2" not in values:
            merged["gamma_r2"] = eq12_gamma_r2(merged["M"], changed.void_ratio, merged["A0"])
        return replace(changed, values=tuple(sorted(merged.items())))

    @property
    def mu_s(self) -> float:
        return self.M / SQRT3

    @property
    def I0_si(self) -> float:
        """I0 for Eq. (4) evaluated in SI: I_SI = I_fit / sqrt(unit/Pa)."""
        return self.I0 / math.sqrt(I0_UNITS[self.I0_pressure_unit])

    @property
    def gamma_r2_eq12(self) -> float:
        return eq12_gamma_r2(self.M, self.void_ratio, self.A0)

    @property
    def implied_critical_ratio(self) -> float:
        """The ratio q^s/p' tends to at large strain with the gamma_r2 in use (m1 = 1)."""
        return SQRT3 * self.A0 * self.gamma_r2 / (1.0 + self.void_ratio) ** 3

    def model(self, *, viscous: bool = True, cap_quasi_static: bool = True, own: tuple[tuple[str, float], ...] = ()) -> ModelParameters:
        """The numbers the equations need (SI; I0 for p' in Pa), with the law's switches and own parameters."""
        values = {name: getattr(self, name) for name in NUMERIC_FIELDS} | {"I0": self.I0_si}
        return ModelParameters(**values, viscous=viscous, cap_quasi_static=cap_quasi_static, own=tuple(own))

    def as_si_dict(self) -> dict[str, Any]:
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("warnings", "void_ratio_given", "file", "file_sha256", "values")}
        out.update({name: getattr(self, name) for name in NUMERIC_FIELDS if name in PARAMETER_FIELDS})  # in a fixed order
        out["void_ratio"] = self.void_ratio
        out["I0_si"] = self.I0_si
        out.update(dict(self.law_values))
        return out

    def derived(self) -> dict[str, tuple[float, str]]:
        """Derived values with their units, for display."""
        return {
            "void_ratio": (self.void_ratio, "1"),
            "gamma_r2": (self.gamma_r2, "1"),
            "gamma_r2_eq12": (self.gamma_r2_eq12, "1"),
            "implied_critical_ratio": (self.implied_critical_ratio, "1"),
            "mu_s": (self.mu_s, "1"),
            "I0_si": (self.I0_si, "1"),
            "G0_at_100kPa": (small_strain_modulus(self.model(), 100e3), "Pa"),
        }


#: the Material's own fields, which with_values replaces as they are (anything else is a parameter's value)
_MATERIAL_FIELDS = {f.name for f in fields(Material)} - {"values"}


def eq12_gamma_r2(M: float, void_ratio: float, A0: float) -> float:
    """Eq. (12): gamma_r2 = M (1+e)^3 / (sqrt(3) A0), which makes q^s -> M p' for m1 = 1."""
    return M * (1.0 + void_ratio) ** 3 / (SQRT3 * A0)


def shipped_names() -> list[str]:
    return sorted(p.stem for p in shipped_dir("materials").glob("*.yaml"))


def _unknown_key(doc: Document, key: str, allowed, path: tuple) -> InputError:
    suggestion = did_you_mean(key, allowed, f"; allowed: {', '.join(sorted(allowed))}")
    return doc.error(f"unknown material field '{key}'{suggestion}", path + (key,))


def material_from_mapping(raw: dict, doc: Document, path: tuple, default_name: str = "inline") -> Material:
    """Build and check a Material from a mapping of field -> value (units allowed); the fields of a
    registered law's own parameters are read and checked as that law describes them."""
    from .laws import own_parameters

    law_fields = own_parameters()
    taken = set(law_fields) & (set(FIELDS) | TEXT_FIELDS)
    if taken:
        raise TypeError(f"a registered law names its own parameter {', '.join(sorted(taken))}, a material field already; rename it")
    allowed = set(FIELDS) | TEXT_FIELDS | set(law_fields)
    values: dict[str, Any] = {}
    law_values: dict[str, float] = {}
    for key, value in raw.items():
        if key not in allowed:
            raise _unknown_key(doc, key, allowed, path)
        if key in TEXT_FIELDS:
            continue
        if key in law_fields:
            parameter = law_fields[key]
            try:
                law_values[key] = units.to_si(value, parameter.dimension)
            except units.UnitError as exc:
                raise doc.error(f"{exc}", path + (key,)) from None
            why = parameter.check(law_values[key])
            if why:
                raise doc.error(why, path + (key,))
            continue
        dim = FIELDS[key][0]
        if dim is None:
            if value not in I0_UNITS:
                raise doc.error(f"expected one of {', '.join(I0_UNITS)}, got {value!r}", path + (key,))
            values[key] = value
            continue
        try:
            values[key] = units.to_si(value, dim)
        except units.UnitError as exc:
            raise doc.error(f"{exc}", path + (key,)) from None
    by_void_ratio = "void_ratio" in values
    if by_void_ratio and any(k in values for k in DENSITY_FIELDS):
        given = ", ".join(k for k in DENSITY_FIELDS if k in values)
        raise doc.error(f"give either void_ratio or e_min, e_max and relative_density, not both (also given: {given})", path + ("void_ratio",))
    missing = [
        k for k, (_, required, _) in FIELDS.items() if required and k not in values and not (by_void_ratio and k in DENSITY_FIELDS)
    ]
    if missing:
        desc = ", ".join(f"{k} ({FIELDS[k][2]})" for k in missing)
        raise doc.error(f"material is missing {desc}", path)
    _check_physical(values, doc, path)

    if by_void_ratio:
        void_ratio = values.pop("void_ratio")
        values.update({k: None for k in DENSITY_FIELDS})
    else:
        void_ratio = values["e_max"] - values["relative_density"] * (values["e_max"] - values["e_min"])
    eq12 = eq12_gamma_r2(values["M"], void_ratio, values["A0"])
    warnings: list[str] = []
    derived = "gamma_r2" not in values
    if derived:
        values["gamma_r2"] = eq12
    else:
        given = values["gamma_r2"]
        if abs(given - eq12) > EQ12_TOLERANCE * eq12:
            implied = SQRT3 * values["A0"] * given / (1.0 + void_ratio) ** 3
            warnings.append(
                f"{default_name}: gamma_r2 = {given * 100:.3g} % differs from Eq. (12) "
                f"({eq12 * 100:.3g} %) by {abs(given / eq12 - 1) * 100:.1f} %; it implies a critical "
                f"ratio q^s/p' -> {implied:.3f} instead of M = {values['M']:.3g} "
                f"(the cap q^s <= M p' still holds)"
            )
    warnings.extend(_implausible(values, default_name))
    name = raw.get("name", default_name)
    pressure_unit = values.pop("I0_pressure_unit", "Pa")
    return Material(
        name=str(name),
        e_min=values.pop("e_min"),
        e_max=values.pop("e_max"),
        relative_density=values.pop("relative_density"),
        values=tuple(sorted((values | law_values).items())),
        I0_pressure_unit=pressure_unit,
        gamma_r2_derived=derived,
        description=str(raw.get("description", "")),
        source=raw.get("source"),
        warnings=tuple(warnings),
        void_ratio_given=void_ratio if by_void_ratio else None,
    )


#: d50 outside this range (m) is unusual enough for sand to be worth a warning
D50_PLAUSIBLE = (1e-6, 20e-3)


def _implausible(values: dict[str, Any], name: str) -> list[str]:
    """Warnings, not errors: values that are legal but unusual for a sand, usually a unit slip."""
    out = []
    d50 = values.get("d50")
    if d50 is not None and not D50_PLAUSIBLE[0] <= d50 <= D50_PLAUSIBLE[1]:
        out.append(f"{name}: d50 = {d50 * 1e3:.4g} mm lies outside 1 um to 20 mm, unusual for a sand; check its unit")
    return out


def _check_physical(values: dict[str, float], doc: Document, path: tuple) -> None:
    def fail(key: str, message: str) -> None:
        raise doc.error(message, path + (key,))

    for key in ("d50", "particle_density", "A0", "gamma_r1", "p_ref", "mu1", "I0", "m1", "M"):
        if key in values and not values[key] > 0:
            fail(key, f"must be positive ({FIELDS[key][2]}), got {values[key]:g}")
    if "gamma_r2" in values and not values["gamma_r2"] > 0:
        fail("gamma_r2", f"must be positive, got {values['gamma_r2']:g}")
    if "void_ratio" in values:
        if not 0.0 < values["void_ratio"] < 5.0:
            fail("void_ratio", f"must lie between 0 and 5 (a sand's void ratio is typically 0.4 to 1.2), got {values['void_ratio']:g}")
    else:
        if not 0.0 <= values["relative_density"] <= 1.0:
            fail("relative_density", f"must lie in [0, 1] (0 % to 100 %), got {values['relative_density']:g}")
        if not values["e_min"] > 0:
            fail("e_min", f"must be positive, got {values['e_min']:g}")
        if not values["e_min"] < values["e_max"]:
            fail("e_max", f"must be larger than e_min ({values['e_min']:g}), got {values['e_max']:g}")
    if not 0.0 <= values["m0"] <= 1.0:
        fail("m0", f"must lie in [0, 1], got {values['m0']:g}")
    if values["M"] >= 3.0:
        fail("M", f"must be below 3 (q = M p' has no drained solution otherwise), got {values['M']:g}")


#: materials read from files, by (file, its modification time and size, name): a batch of cases reads one file once
_LOADED: dict[tuple, Material] = {}


def load_material_file(path: str | Path, name: str | None = None) -> Material:
    try:
        st = os.stat(path)
        key = (os.path.abspath(path), st.st_ino, st.st_mtime_ns, st.st_size, name)
    except OSError:
        key = None
    if key in _LOADED:
        return _LOADED[key]
    material = _read_material_file(path, name)
    if key is not None:
        if len(_LOADED) >= 64:
            _LOADED.clear()
        _LOADED[key] = material
    return material


def _read_material_file(path: str | Path, name: str | None = None) -> Material:
    doc = load_file(path)
    if not isinstance(doc.data, dict):
        raise doc.error("a material file must be a mapping of field: value", ())
    material = material_from_mapping(doc.data, doc, (), default_name=name or Path(path).stem)
    import hashlib

    material = replace(material, file=str(Path(path).resolve()), file_sha256=hashlib.sha256(Path(path).read_bytes()).hexdigest())
    if Path(path).resolve().parent != shipped_dir("materials").resolve():
        material = _with_user_warnings(material)
    return material


def _with_user_warnings(material: Material) -> Material:
    """The shipped Miho sand has mu1 below mu_s on purpose (the paper's values); a user's material is told."""
    from dataclasses import replace

    if material.mu1 < material.mu_s:
        note = (
            f"{material.name}: mu1 = {material.mu1:.4g} is below mu_s = M/sqrt(3) = {material.mu_s:.4g}: the viscous "
            "stress changes sign once the mobilised friction passes mu1 (a faster rate then gives a lower q)"
        )
        return replace(material, warnings=material.warnings + (note,))
    return material


def _looks_like_path(text: str) -> bool:
    return text.endswith((".yaml", ".yml")) or "/" in text or "\\" in text


def resolve_material(spec: Any, doc: Document, path: tuple, base_dir: Path | None = None, loaded: dict | None = None) -> Material:
    """A material given as a shipped name, a file path, an inline mapping or {base: ..., overrides}.

    `loaded`, where given, keeps the named materials found so far (many cases naming one base)."""
    if isinstance(spec, str):
        return _load_named(spec, doc, path, base_dir, loaded)
    if isinstance(spec, dict):
        if "base" in spec:
            base = _load_named(str(spec["base"]), doc, path + ("base",), base_dir, loaded)
            own = {k: v for k, v in spec.items() if k != "base"}
            derived = derive_material(base, own, doc, path)
            return _with_user_warnings(derived) if {"mu1", "M"} & set(own) else derived
        return _with_user_warnings(material_from_mapping(spec, doc, path))
    raise doc.error("expected a material name, a path to a material file, or a mapping of parameters", path)


def derive_material(base: Material, own: dict, doc: Document, path: tuple) -> Material:
    """base with some fields replaced (units allowed), checked as a whole like any material."""
    merged = dict(_raw_of(base))
    # The override's way of giving the density replaces the base's.
    if "void_ratio" in own:
        for k in DENSITY_FIELDS:
            merged.pop(k, None)
    elif any(k in own for k in DENSITY_FIELDS):
        merged.pop("void_ratio", None)
    merged.update(own)
    if "gamma_r2" not in own and base.gamma_r2_derived:
        merged.pop("gamma_r2", None)
    return material_from_mapping(merged, doc, path, default_name=str(own.get("name", base.name)))


def _shipped_path(name: str, base_dir: Path | None) -> Path | None:
    if _looks_like_path(name):
        candidate = Path(name)
        # Relative to the file that names it, never to the working folder: the same protocol, the same material.
        if not candidate.is_absolute() and base_dir is not None:
            candidate = base_dir / candidate
        return candidate
    candidate = shipped_dir("materials") / f"{name}.yaml"
    return candidate if candidate.exists() else None


def _load_named(name: str, doc: Document, path: tuple, base_dir: Path | None, loaded: dict | None = None) -> Material:
    if loaded is not None:
        if name not in loaded:
            loaded[name] = _load_named(name, doc, path, base_dir)
        return loaded[name]
    file = _shipped_path(name, base_dir)
    if file is None:
        hint = closest(name, shipped_names())
        suggestion = f"did you mean '{hint}'? " if hint else ""
        raise doc.error(
            f"unknown material '{name}'; {suggestion}shipped materials: {', '.join(shipped_names())}, "
            "or give a path to a material file",
            path,
        )
    if not file.exists():
        raise doc.error(f"material file '{file}' not found", path)
    return load_material_file(file, name=Path(name).stem)


def _raw_of(material: Material) -> dict:
    """The base material's fields in SI, as a mapping that overrides can update."""
    # Already SI: marked so, as bare numbers for dimensional fields are refused from users.
    raw: dict[str, Any] = {
        k: (units.SI(v) if isinstance(v, float) else v)
        for k in FIELDS
        if k != "void_ratio" and (v := getattr(material, k)) is not None and not (isinstance(v, float) and math.isnan(v))
    }
    if material.void_ratio_given is not None:
        raw["void_ratio"] = material.void_ratio_given
    raw.update({k: units.SI(v) for k, v in material.law_values})
    raw["name"] = material.name
    if material.description:
        raw["description"] = material.description
    if material.source is not None:
        raw["source"] = material.source
    return raw


#: how `materials show` writes each field: (unit, factor from SI); fractions shown as percentages
SHOW_UNITS = {"d50": ("mm", 1e3), "particle_density": ("kg/m^3", 1.0), "p_ref": ("kPa", 1e-3)}
SHOW_PERCENT = {"relative_density", "gamma_r1", "gamma_r2"}


def summary_lines(m: Material) -> list[str]:
    """A material's parameters with their units and meaning, then its derived values (`triaxlab materials show`)."""
    lines = [f"{m.name}: {m.description}"]
    for key, (_, _, desc) in FIELDS.items():
        value = m.void_ratio_given if key == "void_ratio" else getattr(m, key)
        if value is None or (isinstance(value, float) and math.isnan(value)) or (key == "I0_pressure_unit" and math.isnan(m.I0)):
            continue
        if key in SHOW_UNITS:
            unit, k = SHOW_UNITS[key]
            text = f"{value * k:.6g} {unit}"
        elif key in SHOW_PERCENT:
            text = f"{value * 100:.4g} %"
        else:
            text = f"{value}" if isinstance(value, str) else f"{value:.6g}"
        if key == "gamma_r2" and m.gamma_r2_derived:
            text += "  (derived by Eq. 12)"
        lines.append(f"  {key:<18} {text:<22} {desc}")
    from .laws import own_parameters

    described = own_parameters()
    for key, value in m.law_values:
        q = described.get(key)
        lines.append(f"  {key:<18} {(q.text(value) if q else f'{value:.6g}'):<22} {q.meaning if q else ''}  (read by its law only)")
    d = m.derived()
    lines += [
        "derived:",
        f"  {'void ratio e':<24} {d['void_ratio'][0]:.4f}",
        f"  {'gamma_r2 by Eq. (12)':<24} {d['gamma_r2_eq12'][0] * 100:.4g} %",
        f"  {'implied q^s/p limit':<24} {d['implied_critical_ratio'][0]:.4f}  (M = {m.M:g})",
        f"  {'mu_s = M/sqrt(3)':<24} {d['mu_s'][0]:.4f}" + ("" if math.isnan(m.mu1) else f"  (mu1 = {m.mu1:g})"),
    ] + ([] if math.isnan(m.I0) else [f"  {'I0 in SI':<24} {d['I0_si'][0]:.4g}  (printed {m.I0:g}, fitted with p' in {m.I0_pressure_unit})"]) + [
        f"  {'G0 at 100 kPa':<24} {d['G0_at_100kPa'][0] / 1e6:.2f} MPa",
    ]
    return lines
