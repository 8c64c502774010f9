"""Reading the mixture part of a case file: a size distribution of the one particle type
(`[particles.size]`), or several particle types (`[types.NAME]`) each with its material, share,
sizes and wall friction, and the friction between every two of them (`[friction]`, keys `a-b`).

    [particles.size]                      [types.small]               [friction]
    distribution = "discrete"             material = "rapeseed"       small-small = 0.3
    diameters = [0.0016, 0.0024]          number_fraction = 0.5       small-large = 0.35
    number_fractions = [0.5, 0.5]         diameter = 0.0016           large-large = 0.4
                                          wall_friction = 0.3

Continuous laws: distribution = "normal" (mean, std), "lognormal" (median, log_std = the std of
ln d), "uniform" (minimum, maximum); minimum/maximum cut a normal or log-normal off (default:
3 standard deviations either side); `classes` fixes the number of size classes.
Every mistake is refused with the file, line, key and a fix, by the case reader's `fail`.
"""

from __future__ import annotations

import math
import re
from typing import Any

from contactnet.case.classes import SINGLE_TYPE_NAME
from contactnet.case.materials import Material
from contactnet.case.model import (FRACTION_BASES, MAX_SIZE_CLASSES, MIN_SIZE_CLASSES, SIZE_DISTRIBUTIONS, Mixture,
                                   ParticleType, SizeDistribution)

MIXTURE_SECTIONS = ("types", "friction")
# how far the fractions may miss 1: a user's rounded thirds (0.333, 0.333, 0.334) are exact
FRACTION_SUM_TOLERANCE = 1e-6
# default cut-offs of a normal or log-normal law: this many standard deviations either side
DEFAULT_CUTOFF_STDS = 3.0
_SIZE_KEYS = {"distribution": str, "diameters": list, "number_fractions": list, "mass_fractions": list,
              "mean": (int, float), "std": (int, float), "median": (int, float), "log_std": (int, float),
              "minimum": (int, float), "maximum": (int, float), "classes": int}
_LAW_KEYS = {"discrete": ("diameters", "number_fractions", "mass_fractions"),
             "normal": ("mean", "std", "minimum", "maximum", "classes"),
             "lognormal": ("median", "log_std", "minimum", "maximum", "classes"),
             "uniform": ("minimum", "maximum", "classes")}
_TYPE_KEYS = {"material": (str, dict), "number_fraction": (int, float), "mass_fraction": (int, float),
              "diameter": (int, float), "size": dict, "wall_friction": (int, float)}
_TYPE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


class _Table:
    """Typed access to one table of the mixture (`section` is its dotted TOML name, `key` where
    its errors point when the table was written inline)."""

    def __init__(self, r, section: str, data: dict, schema: dict, parent: tuple[str, str]):
        self.r, self.section, self.data, self.schema, self.parent = r, section, data, schema, parent

    def fail(self, key: str | None, what: str, fix: str):
        if self.r.line_of(self.section) is None:       # an inline table: point at its key in the parent
            return self.r.fail(self.parent[0], self.parent[1], what, fix)
        return self.r.fail(self.section, key, what, fix)

    def check_keys(self) -> None:
        for key in self.data:
            if key not in self.schema:
                raise self.fail(key, f"unknown key '{key}' in [{self.section}]",
                                f"allowed keys in [{self.section}]: {', '.join(self.schema)}")

    def get(self, key: str, default: Any = None) -> Any:
        if key not in self.data:
            return default
        value, expected = self.data[key], self.schema[key]
        if isinstance(value, bool) or not isinstance(value, expected):
            names = expected.__name__ if isinstance(expected, type) else " or ".join(t.__name__ for t in expected)
            raise self.fail(key, f"'{self.section}.{key}' must be {names}, got {value!r}", f"give {key} a {names}")
        return value

    def number(self, key: str, default: float | None = None, *, allow_zero: bool = False,
               required: bool = False) -> float | None:
        value = self.get(key)
        if value is None:
            if required:
                raise self.fail(None, f"[{self.section}] lacks '{key}'", f"add `{key} = ...` to [{self.section}]")
            return default
        self.r.check_magnitude(self.section, key, f"{self.section}.{key}", value)
        bound = ">= 0" if allow_zero else "> 0"
        if value < 0 or (value == 0 and not allow_zero):
            raise self.fail(key, f"'{self.section}.{key}' = {value!r} is not physical: it must be {bound}",
                            f"give {key} a finite value {bound} (sizes in metres)")
        return float(value)

    def numbers(self, key: str, *, allow_zero: bool) -> tuple[float, ...]:
        values = self.get(key)
        if values is None or not values:
            raise self.fail(key, f"'{self.section}.{key}' must be a non-empty list of numbers",
                            f"give {key} = [ ... ] with one number per size class")
        out = []
        for v in values:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise self.fail(key, f"'{self.section}.{key}' holds {v!r}, not a number", "give numbers only")
            if v < 0 or (v == 0 and not allow_zero):
                what = "a size" if not allow_zero else "a fraction"
                raise self.fail(key, f"'{self.section}.{key}' holds {v!r}: {what} must be "
                                f"{'>= 0' if allow_zero else '> 0'}",
                                "give every diameter in metres, > 0 (e.g. 0.002 for 2 mm)" if not allow_zero
                                else "give every fraction >= 0")
            if not allow_zero:
                self.r.check_magnitude(self.section, key, f"{self.section}.{key}", v)
            out.append(float(v))
        return tuple(out)


def _check_sum(table: _Table, key: str, values, what: str) -> None:
    total = math.fsum(values)
    if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
        raise table.fail(key, f"the {what} sum to {total:.9g}, not 1",
                         f"scale them so that they sum to 1 (divide each by {total:.9g})")


def read_size(r, section: str, data: dict, parent: tuple[str, str]) -> SizeDistribution:
    """A size distribution table (see the module)."""
    t = _Table(r, section, data, _SIZE_KEYS, parent)
    t.check_keys()
    kind = t.get("distribution")
    if kind not in SIZE_DISTRIBUTIONS:
        raise t.fail("distribution", f"'{section}.distribution' = {kind!r} is not one of {', '.join(SIZE_DISTRIBUTIONS)}",
                     f"give distribution = one of {', '.join(repr(k) for k in SIZE_DISTRIBUTIONS)}")
    for key in data:
        if key != "distribution" and key not in _LAW_KEYS[kind]:
            raise t.fail(key, f"'{key}' does not apply to a {kind} distribution",
                         f"a {kind} distribution takes {', '.join(_LAW_KEYS[kind])}")
    if kind == "discrete":
        return _discrete(t, section)
    classes = t.get("classes")
    if classes is not None and not MIN_SIZE_CLASSES <= classes <= MAX_SIZE_CLASSES:
        raise t.fail("classes", f"'{section}.classes' = {classes} is outside {MIN_SIZE_CLASSES} to {MAX_SIZE_CLASSES}",
                     f"give {MIN_SIZE_CLASSES} to {MAX_SIZE_CLASSES} classes, or leave it out to let contactnet "
                     "choose enough for 1 % in the moments")
    if kind == "normal":
        mean, std = t.number("mean", required=True), t.number("std", required=True)
        lo, hi = mean - DEFAULT_CUTOFF_STDS * std, mean + DEFAULT_CUTOFF_STDS * std
        if "minimum" not in data and lo <= 0.0:
            raise t.fail("std", f"the normal law of mean {mean:g} m and std {std:g} m reaches sizes <= 0 within "
                         f"{DEFAULT_CUTOFF_STDS:g} standard deviations", "give minimum = ... (> 0 m) to cut it off")
        size = SizeDistribution(kind, mean=mean, std=std, minimum=t.number("minimum", lo), maximum=t.number("maximum", hi),
                                classes=classes)
    elif kind == "lognormal":
        median, log_std = t.number("median", required=True), t.number("log_std", required=True)
        size = SizeDistribution(kind, median=median, log_std=log_std,
                                minimum=t.number("minimum", median * math.exp(-DEFAULT_CUTOFF_STDS * log_std)),
                                maximum=t.number("maximum", median * math.exp(DEFAULT_CUTOFF_STDS * log_std)),
                                classes=classes)
    else:
        size = SizeDistribution(kind, minimum=t.number("minimum", required=True),
                                maximum=t.number("maximum", required=True), classes=classes)
    if not size.maximum > size.minimum:
        raise t.fail("maximum", f"'{section}.maximum' = {size.maximum:g} m is not above minimum = {size.minimum:g} m",
                     "give maximum > minimum (the cut-offs of the sizes, in metres)")
    return size


def _discrete(t: _Table, section: str) -> SizeDistribution:
    diameters = t.numbers("diameters", allow_zero=False)
    given = [k for k in ("number_fractions", "mass_fractions") if k in t.data]
    if len(given) != 1:
        raise t.fail("diameters", f"[{section}] needs exactly one of number_fractions or mass_fractions "
                     f"(it has {', '.join(given) or 'neither'})",
                     "give number_fractions = [...] (shares of the count) or mass_fractions = [...] (of the mass)")
    key = given[0]
    fractions = t.numbers(key, allow_zero=True)
    if len(fractions) != len(diameters):
        raise t.fail(key, f"'{section}.{key}' has {len(fractions)} entries for {len(diameters)} diameters",
                     "give one fraction per diameter")
    if len(set(diameters)) != len(diameters):
        raise t.fail("diameters", f"'{section}.diameters' lists a diameter twice", "list each diameter once")
    _check_sum(t, key, fractions, f"{key.replace('_', ' ')} of [{section}]")
    return SizeDistribution("discrete", diameters, fractions, basis=key.split("_")[0])


def read_mixture(r, particles: dict) -> Mixture | None:
    """The case's mixture, or None for one type of one diameter. `r` is the case reader
    (contactnet.case.reader._Reader); `particles` the [particles] table."""
    has_types = "types" in r.data
    if "friction" in r.data and not has_types:
        raise r.fail("friction", None, "[friction] is given but no [types.NAME]: there is one particle type",
                     "give the friction in particles.friction, or define the types as [types.NAME] sections")
    if not has_types:
        if "size" not in particles:
            return None
        size = read_size(r, "particles.size", _table(r, "particles", "size", particles["size"]), ("particles", "size"))
        material = r.material("particles", "rapeseed")
        friction = float(r.positive("particles", "friction", 0.3, allow_zero=True))
        wall = float(r.positive("walls", "friction", friction, allow_zero=True))
        return Mixture((ParticleType(SINGLE_TYPE_NAME, material, 1.0, size, wall),), ((friction,),))
    for key in ("material", "friction", "size"):
        if key in particles:
            raise r.fail("particles", key, f"particles.{key} cannot be given with [types.NAME]: each type has its own",
                         "move it into each [types.NAME] section (friction into [friction] as name-name keys)")
    return _types(r)


def _table(r, section: str, key: str, value: Any) -> dict:
    if not isinstance(value, dict):
        raise r.fail(section, key, f"'{section}.{key}' must be a table, got {value!r}",
                     f"write it as a [{section}.{key}] section or an inline table {{ ... }}")
    return value


def _types(r) -> Mixture:
    raw = _table(r, "", "types", r.data["types"])
    if not raw:
        raise r.fail("", "types", "[types] names no particle type", "add [types.NAME] sections, one per type")
    wall_default = float(r.positive("walls", "friction", 0.3, allow_zero=True))
    types, bases = [], set()
    for name, data in raw.items():
        section = f"types.{name}"
        if not _TYPE_NAME.match(name):
            raise r.fail(section, None, f"type name {name!r} cannot be used",
                         "name a type with a letter then letters, digits or '_' (no '-': it joins names in [friction])")
        t = _Table(r, section, _table(r, "types", name, data), _TYPE_KEYS, ("types", name))
        t.check_keys()
        basis_keys = [k for k in ("number_fraction", "mass_fraction") if k in t.data]
        if len(basis_keys) != 1:
            raise t.fail(None, f"[{section}] needs exactly one of number_fraction or mass_fraction",
                         "give number_fraction = ... (share of the count) or mass_fraction = ... (of the mass)")
        bases.add(basis_keys[0])
        fraction = t.number(basis_keys[0], allow_zero=True)
        if ("diameter" in t.data) == ("size" in t.data):
            raise t.fail(None, f"[{section}] needs exactly one of diameter or size",
                         "give diameter = ... (one size, metres) or a size distribution table size = { ... }")
        size = (SizeDistribution("discrete", (t.number("diameter"),), (1.0,)) if "diameter" in t.data
                else read_size(r, f"{section}.size", t.data["size"], (section, "size")))
        material = _type_material(r, t, section)
        types.append(ParticleType(name, material, fraction, size,
                                  t.number("wall_friction", wall_default, allow_zero=True)))
    if len(bases) > 1:
        raise r.fail(f"types.{types[0].name}", None, "some types give number_fraction and others mass_fraction",
                     "give every type the same kind of fraction")
    basis = bases.pop().split("_")[0]
    fractions = [t.fraction for t in types]
    if abs(math.fsum(fractions) - 1.0) > FRACTION_SUM_TOLERANCE:
        raise r.fail(f"types.{types[0].name}", f"{basis}_fraction",
                     f"the {basis}_fraction of the types sum to {math.fsum(fractions):.9g}, not 1",
                     f"scale them so that they sum to 1 (divide each by {math.fsum(fractions):.9g})")
    return Mixture(tuple(types), _friction_matrix(r, [t.name for t in types]), basis)


def _type_material(r, t: _Table, section: str) -> Material:
    value = t.get("material", "rapeseed")
    from_reader = r.material_value(section, value)
    if from_reader.is_rigid:
        raise t.fail("material", f"type {section} cannot be of material 'rigid'", "'rigid' is for walls only")
    return from_reader


def _friction_matrix(r, names: list[str]) -> tuple[tuple[float, ...], ...]:
    """The [friction] table as a symmetric matrix over the types; every pair must be given once."""
    raw = _table(r, "", "friction", r.data.get("friction", {}))
    index = {n: k for k, n in enumerate(names)}
    matrix: list[list[float | None]] = [[None] * len(names) for _ in names]
    for key, value in raw.items():
        a, sep, b = key.partition("-")
        if not sep or a not in index or b not in index:
            raise r.fail("friction", key, f"'friction.{key}' does not name two types",
                         f"write keys as name-name with the types {', '.join(names)} (e.g. {names[0]}-{names[-1]})")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
            raise r.fail("friction", key, f"'friction.{key}' = {value!r} must be a number >= 0",
                         "give the Coulomb friction coefficient (e.g. 0.3)")
        i, j = index[a], index[b]
        if matrix[i][j] is not None:
            raise r.fail("friction", key, f"the friction of {a} and {b} is given twice", f"keep one of {a}-{b}, {b}-{a}")
        matrix[i][j] = matrix[j][i] = float(value)
    for i, a in enumerate(names):
        for j in range(i, len(names)):
            if matrix[i][j] is None:
                b = names[j]
                raise r.fail("friction", None, f"[friction] lacks the pair {a}-{b}",
                             f"add `{a}-{b} = ...` to [friction] (every pair of types, each type with itself too)")
    return tuple(tuple(float(v) for v in row) for row in matrix)
