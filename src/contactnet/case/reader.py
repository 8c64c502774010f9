"""Reading a case file: the schema of a TOML scene and a located reader that turns it into a
validated, typed `Case`.

Every mistake a user can make in a case file is caught here, before anything is launched,
with the file, the line, the key, the value given and what is allowed. Limits that need the
derived time step (the step budget, the size of the output) are checked by
`contactnet.engines.limits`, which locates its errors with `key_location`.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from contactnet.case.materials import NAMED_MATERIALS, Material
from contactnet.case.model import (CONTACT_MODELS, CONTAINER_SHAPES, DUMP_KINDS, EFFECTS, FILLING_METHODS,
                                   MAX_FLOOR_DROP_IN_DIAMETERS, MAX_FLOOR_SPEED, MAX_PARTICLES, MAX_SEED,
                                   RANDOM_CLOSE_PACKING, TEXT_READER, WALL_KINDS, Case, Contact, Container, Filling,
                                   Mixture, Numerics, Output, Particles, Settlement, Walls)
from contactnet.case.classes import capacity, mean_particle_volume
from contactnet.case.mixture_reader import MIXTURE_SECTIONS, read_mixture
from contactnet.case.shipped import HOW_TO_SEE
from contactnet.case.user_mesh import MESH_UNITS, load_user_mesh
from contactnet.case.safe_text import comment_problem, control_characters
from contactnet.errors import ContactnetError, locate


_SCHEMA: dict[str, dict[str, type | tuple[type, ...]]] = {
    "": {"name": str, "description": str, "seed": int},
    "particles": {"count": int, "diameter": (int, float), "material": (str, dict),
                  "friction": (int, float), "rolling_friction": (int, float), "size": dict},
    "walls": {"material": (str, dict), "friction": (int, float)},
    "container": {"shape": str, "side_in_diameters": (int, float),
                  "diameter_in_diameters": (int, float), "height_in_diameters": (int, float),
                  "walls": str, "file": str, "units": str},
    "filling": {"method": str, "rate": (int, float), "drop_height_in_diameters": (int, float),
                "initial_speed": (int, float), "stream_fraction": (int, float),
                "fill_height_in_diameters": (int, float)},
    "contact": {"model": str, "effective_modulus": str, "limit_force": bool,
                "restitution_speed": (int, float)},
    "numerics": {"timestep": (int, float), "timestep_rayleigh_fraction": (int, float),
                 "skin_in_diameters": (int, float), "settle_max_speed": (int, float),
                 "settle_kinetic_energy": (int, float), "check_interval": (int, float),
                 "max_time": (int, float), "allow_unstable_timestep": bool},
    "effects": {"enabled": list, "gravity": (int, float)},
    "output": {"dumps": list, "every": (int, float), "vtk": bool},
    "settlement": {"floor_drop_in_diameters": (int, float), "floor_speed": (int, float)},
}
_MATERIAL_KEYS = {"youngs_modulus": (int, float), "poisson_ratio": (int, float),
                  "bulk_viscosity": (int, float), "viscous_poisson": (int, float),
                  "density": (int, float), "name": str}
_MATERIAL_NUMBERS = ("youngs_modulus", "poisson_ratio", "bulk_viscosity", "viscous_poisson", "density")
_REQUIRED_SECTIONS = ("particles", "container", "filling")
# SI values of a granular scene span about 1e-20 (the kinetic energy of a settled micron grain)
# to 1e12 (steel's modulus is 2e11); beyond 1e-30..1e30 products such as m v^2 or E R^1/2 d^3/2
# leave the range of a double or lose every digit, so such a value is a typo, not a scene.
MAGNITUDE_RANGE = (1e-30, 1e30)
# Heights are where spheres are created: below one diameter a sphere cannot be placed above the floor.
MIN_HEIGHT_IN_DIAMETERS = 1.0
# characters that would turn a case name into another path (runs are stored under case names)
_PATH_CHARACTERS = ("/", "\\")


def line_of(text: str, section: str, key: str | None = None) -> int | None:
    """The 1-based line of `key` in `[section]` of a case file's text (section "" is the top
    level); the section's header line when the key is absent, None when the section is."""
    lines = text.splitlines()
    start = 0
    if section:
        pat = re.compile(r"^\s*\[\s*" + re.escape(section) + r"\s*\]")
        for i, line in enumerate(lines):
            if pat.match(line):
                start = i
                break
        else:
            return None
    if key is None:
        return start + 1
    kpat = re.compile(r"^\s*" + re.escape(key) + r"\s*=")
    for i in range(start, len(lines)):
        if i > start and section and lines[i].lstrip().startswith("["):
            break
        if not section and lines[i].lstrip().startswith("["):
            break
        if kpat.match(lines[i]):
            return i + 1
    return start + 1 if section else None


def key_location(case: Case, dotted_key: str) -> str:
    """'file, line N, key K' of a dotted key ('numerics.timestep') of a loaded case, for the
    errors of checks that run after the case was read."""
    section, _, key = dotted_key.rpartition(".")
    line = line_of(case.text, section, key) if case.text else None
    return locate(case.source or "<case>", line, dotted_key)


def _type_names(expected: type | tuple[type, ...]) -> str:
    return expected.__name__ if isinstance(expected, type) else " or ".join(t.__name__ for t in expected)


def _magnitude_problem(value: float) -> str | None:
    """Why a number cannot be an SI value of a scene (None when it can)."""
    if not math.isfinite(value):
        return "is not a finite number"
    lo, hi = MAGNITUDE_RANGE
    if value != 0 and not lo <= abs(value) <= hi:
        return f"is outside the magnitudes {lo:g} to {hi:g} that any SI value of a granular scene lies in"
    return None


class _Reader:
    """Typed access to the parsed TOML that turns every problem into a located error."""

    def __init__(self, path: Path, text: str, data: dict):
        self.path, self.text, self.data = path, text, data

    def line_of(self, section: str, key: str | None = None) -> int | None:
        return line_of(self.text, section, key)

    def fail(self, section: str, key: str | None, what: str, fix: str) -> ContactnetError:
        dotted = f"{section}.{key}" if section and key else (key or section)
        return ContactnetError(what, locate(self.path, self.line_of(section, key), dotted), fix)

    def table(self, section: str) -> dict:
        raw = self.data.get(section, {}) if section else self.data
        if not isinstance(raw, dict):
            raise self.fail("", section, f"'{section}' must be a table ([{section}]), not a value",
                            f"write it as a [{section}] section")
        return raw

    def get(self, section: str, key: str, default: Any = None, *, required: bool = False) -> Any:
        tab = self.table(section)
        if key not in tab:
            if required:
                raise self.fail(section, None, f"missing required key '{key}' in [{section}]",
                                f"add `{key} = ...` to the [{section}] section")
            return default
        value = tab[key]
        expected = _SCHEMA[section][key]
        # bool is an int in Python: refuse true/false where a number is expected
        if isinstance(value, bool) and expected is not bool:
            ok = False
        else:
            ok = isinstance(value, expected)
        if not ok:
            names = _type_names(expected)
            raise self.fail(section, key, f"'{key}' must be {names}, got {value!r} ({type(value).__name__})",
                            f"give {key} a value of type {names}")
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            self.check_magnitude(section, key, key, value)
        return value

    def check_magnitude(self, section: str, key: str, label: str, value: float) -> None:
        problem = _magnitude_problem(value)
        if problem:
            raise self.fail(section, key, f"'{label}' = {value!r} {problem}",
                            f"give {label} as a finite number in SI units (metres, seconds, kilograms, "
                            "pascals; a ratio as it is) and check its exponent")

    def positive(self, section: str, key: str, default: Any = None, *, required: bool = False,
                 allow_zero: bool = False) -> Any:
        value = self.get(section, key, default, required=required)
        if value is None:
            return None
        if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
            bound = ">= 0" if allow_zero else "> 0"
            raise self.fail(section, key, f"'{key}' = {value!r} is not physical: it must be {bound}",
                            f"set {key} to a finite value {bound}")
        return value

    def choice(self, section: str, key: str, allowed: tuple[str, ...], default: str | None = None) -> str:
        value = self.get(section, key, default, required=default is None)
        if value not in allowed:
            raise self.fail(section, key, f"'{key}' = {value!r} is not one of {', '.join(allowed)}",
                            f"use one of: {', '.join(repr(a) for a in allowed)}")
        return value

    def names(self, section: str, key: str, default: list[str], allowed: tuple[str, ...], label: str) -> list[str]:
        """A list of names from `allowed` (effects, dumps), each a string, none twice."""
        values = self.get(section, key, default)
        for v in values:
            if v not in allowed:
                raise self.fail(section, key, f"unknown {label} {v!r}", f"{label}s are: {', '.join(allowed)}")
        repeated = sorted({v for v in values if values.count(v) > 1})
        if repeated:
            raise self.fail(section, key, f"{section}.{key} names {', '.join(map(repr, repeated))} twice",
                            f"list each {label} once")
        return values

    def check_keys(self) -> None:
        for section, value in self.data.items():
            if section in MIXTURE_SECTIONS:
                continue        # checked by contactnet.case.mixture_reader
            if isinstance(value, dict):
                if section not in _SCHEMA or section == "":
                    raise self.fail(section, None, f"unknown section [{section}]",
                                    f"allowed sections: {', '.join('[' + s + ']' for s in _SCHEMA if s)}")
                for key in value:
                    if key not in _SCHEMA[section]:
                        allowed = ", ".join(_SCHEMA[section])
                        raise self.fail(section, key, f"unknown key '{key}' in [{section}]",
                                        f"allowed keys in [{section}]: {allowed}")
            elif section not in _SCHEMA[""]:
                raise self.fail("", section, f"unknown top-level key '{section}'",
                                f"allowed top-level keys: {', '.join(_SCHEMA[''])}; sections: "
                                + ", ".join('[' + s + ']' for s in _SCHEMA if s))
        for section in _REQUIRED_SECTIONS:
            if section not in self.data:
                raise ContactnetError(f"missing required section [{section}]", str(self.path),
                                      f"add a [{section}] section (see the case-file reference in README.md)")

    def check_strings(self) -> None:
        """No control character in any string or key of the file (they could reach a deck)."""
        for section, key, label, text in _strings(self.data):
            bad = control_characters(text)
            if bad:
                # a key is echoed in the location: escaped, so the message stays one line each
                key = key.encode("unicode_escape").decode("ascii") if control_characters(key) else key
                raise self.fail(section, key, f"{label} contains the control character(s) {', '.join(bad)} "
                                f"({text!r})", "write it on one line without control characters: a newline "
                                "in a value that reaches the LIGGGHTS deck would add commands to it")

    def material(self, section: str, default: str | Material) -> Material:
        return self.material_value(section, self.get(section, "material", default))

    def material_value(self, section: str, value: str | dict | Material) -> Material:
        """A material given by name or inline table at `section`.material."""
        if isinstance(value, Material):
            return value
        if isinstance(value, str):
            if value not in NAMED_MATERIALS:
                raise self.fail(section, "material", f"unknown material {value!r}",
                                f"use one of {', '.join(NAMED_MATERIALS)} or an inline table "
                                "{ youngs_modulus = ..., poisson_ratio = ..., bulk_viscosity = ..., "
                                "viscous_poisson = ..., density = ... }")
            return NAMED_MATERIALS[value]
        return Material(name=str(value.get("name", "custom")), **self.material_numbers(section, value))

    def material_numbers(self, section: str, value: dict) -> dict[str, float]:
        """The five numbers of an inline material table, each checked."""
        for k in value:
            if k not in _MATERIAL_KEYS:
                raise self.fail(section, "material", f"unknown material property '{k}'",
                                f"allowed: {', '.join(_MATERIAL_KEYS)}")
        if "name" in value and not isinstance(value["name"], str):
            raise self.fail(section, "material", f"material 'name' must be str, got {value['name']!r}",
                            "give the material's name in quotes")
        props = {}
        for k in _MATERIAL_NUMBERS:
            if k not in value:
                raise self.fail(section, "material", f"material table lacks '{k}'",
                                f"give all of youngs_modulus, poisson_ratio, bulk_viscosity, viscous_poisson, density")
            v = value[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise self.fail(section, "material", f"material '{k}' must be a number, got {v!r}",
                                f"give {k} as a number in SI units")
            self.check_magnitude(section, "material", f"material {k}", v)
            props[k] = float(v)
        for k in ("poisson_ratio", "viscous_poisson"):
            if not 0.0 <= props[k] < 0.5:
                raise self.fail(section, "material", f"material {k} = {props[k]} is outside [0, 0.5)",
                                f"a Poisson-like ratio must satisfy 0 <= {k} < 0.5")
        for k in ("youngs_modulus", "bulk_viscosity", "density"):
            if not props[k] > 0.0:
                raise self.fail(section, "material", f"material {k} = {props[k]} must be > 0",
                                f"give {k} > 0 in SI units")
        return props


def _strings(data: dict, section: str = ""):
    """(section, key, label, text) of every string and key in the parsed TOML, lists and inline tables included."""
    for key, value in data.items():
        if isinstance(value, dict) and not section:
            yield from _strings(value, key)
            continue
        where = f"{section}.{key}" if section else key
        yield section, str(key), f"the key name {key!r}", str(key)
        items = value if isinstance(value, list) else list(value.values()) if isinstance(value, dict) else [value]
        for item in items:
            if isinstance(item, str):
                yield section, str(key), f"'{where}'", item


def load_case(path: str | Path) -> Case:
    """Read and validate a TOML case file. Raises ContactnetError naming file, line and key."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ContactnetError(f"case file not found: {path}", str(path),
                              f"check the path; {HOW_TO_SEE}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ContactnetError(f"cannot read case file: {exc}", str(path), "make sure it is a UTF-8 text file") from None
    return parse_case(text, path)


def parse_case(text: str, path: str | Path = "<case>") -> Case:
    """Validate TOML text as a case (see load_case)."""
    path = Path(path)
    r = _Reader(path, text, _toml(text, path))
    r.check_strings()     # first: a key with a newline must not be echoed raw by check_keys
    r.check_keys()
    mixture = read_mixture(r, r.table("particles"))
    particles = _particles(r, mixture)
    walls = Walls(material=r.material("walls", particles.material),
                  friction=float(r.positive("walls", "friction", particles.friction, allow_zero=True)))
    container = _container(r, particles.diameter)
    filling, contact, numerics = _filling(r, container), _contact(r), _numerics(r)
    effects, output = _effects(r, particles), _output(r)
    name, description = _name(r, path), _description(r)
    gravity = float(r.positive("effects", "gravity", 9.81))
    case = Case(name=name, description=description, seed=_seed(r), particles=particles, walls=walls,
                container=container, filling=filling, contact=contact, numerics=numerics, effects=effects,
                gravity=gravity, output=output, mixture=mixture, settlement=_settlement(r, container, effects),
                source=path, text=text)
    _check_sizes_fit(case, r)
    if mixture is not None and case.contact.model != "kuwabara_kono":
        raise r.fail("contact", "model", f"contact.model = {case.contact.model!r} is calibrated for one particle "
                     "size and material; this case has a size distribution or several types",
                     "use contact.model = \"kuwabara_kono\" (each class pair gets its own law)")
    _check_capacity(case, r)
    return case


def _toml(text: str, path: Path) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        raise ContactnetError(f"case file is not valid TOML: {exc}",
                              locate(path, int(m.group(1)) if m else None),
                              "fix the TOML syntax (strings in quotes, one key = value per line)") from None


def _name(r: _Reader, path: Path) -> str:
    """The case's name (default: the file name): it labels the deck and names run folders."""
    name = r.get("", "name", path.stem) or path.stem
    problem = comment_problem(name)
    if problem is None and (any(c in name for c in _PATH_CHARACTERS) or name in (".", "..")):
        problem = "it would name a folder outside the runs folder (runs are stored under case names)"
    if problem:
        raise r.fail("", "name", f"'name' = {name!r} cannot be used: {problem}",
                     "use letters, digits, '_', '-' or '.' (e.g. name = \"cuboid_centric\")")
    return name


def _description(r: _Reader) -> str:
    description = r.get("", "description", "")
    problem = comment_problem(description)
    if problem:
        raise r.fail("", "description", f"'description' cannot be written into the deck: {problem}",
                     "end the description with a word or a full stop")
    return description


def _seed(r: _Reader) -> int:
    seed = r.get("", "seed", 1)
    if not 1 <= seed <= MAX_SEED:
        raise r.fail("", "seed", f"'seed' = {seed} must be an integer from 1 to {MAX_SEED}",
                     "LIGGGHTS needs a positive seed below INT_MAX (a large prime such as "
                     "32452843 is customary)")
    return seed


def _particles(r: _Reader, mixture: Mixture | None) -> Particles:
    """[particles]; with several types, material and friction are the first type's (the classes
    of contactnet.case.classes carry each type's own)."""
    several = mixture is not None and "types" in r.data
    material = mixture.types[0].material if several else r.material("particles", "rapeseed")
    if material.is_rigid:
        raise r.fail("particles", "material", f"particles cannot be of material {material.name!r}: a rigid "
                     "(infinitely stiff, infinitely dense) sphere has no contact time and no mass",
                     "'rigid' is for walls only; give the particles 'rapeseed' or an inline table "
                     "{ youngs_modulus = ..., poisson_ratio = ..., bulk_viscosity = ..., viscous_poisson = ..., density = ... }")
    count = r.get("particles", "count", required=True)
    if count < 1:
        raise r.fail("particles", "count", f"'count' = {count} must be at least 1", "request one particle or more")
    if count > MAX_PARTICLES:
        raise r.fail("particles", "count", f"'count' = {count} is above the {MAX_PARTICLES:,} particles "
                     "contactnet can run and analyse", f"request at most {MAX_PARTICLES:,} particles")
    return Particles(
        count=count,
        diameter=float(r.positive("particles", "diameter", required=True)),
        material=material,
        friction=mixture.friction[0][0] if several else float(r.positive("particles", "friction", 0.3, allow_zero=True)),
        rolling_friction=float(r.positive("particles", "rolling_friction", 0.0, allow_zero=True)),
    )


def _container(r: _Reader, diameter: float) -> Container:
    shape = r.choice("container", "shape", CONTAINER_SHAPES)
    if shape == "mesh":
        return _mesh_container(r, diameter)
    for key in ("file", "units"):
        if key in r.table("container"):
            raise r.fail("container", key, f"'{key}' applies to a container given as a mesh file only",
                         f"remove '{key}', or set shape = \"mesh\" and give the file")
    walls = r.choice("container", "walls", WALL_KINDS, "primitive")
    width_key = "side_in_diameters" if shape == "cuboid" else "diameter_in_diameters"
    other_key = "diameter_in_diameters" if shape == "cuboid" else "side_in_diameters"
    if other_key in r.table("container"):
        raise r.fail("container", other_key, f"'{other_key}' does not apply to a {shape}",
                     f"a {shape} takes '{width_key}'")
    container = Container(shape, float(r.positive("container", width_key, required=True)),
                          float(r.positive("container", "height_in_diameters", required=True)), walls=walls)
    if container.width_in_diameters < 1.0:
        raise r.fail("container", width_key, f"'{width_key}' = {container.width_in_diameters} is narrower than one particle",
                     "the container must be at least 1 particle diameter wide")
    if container.height_in_diameters < MIN_HEIGHT_IN_DIAMETERS:
        raise r.fail("container", "height_in_diameters",
                     f"'height_in_diameters' = {container.height_in_diameters} is lower than one particle",
                     f"the container must be at least {MIN_HEIGHT_IN_DIAMETERS:g} particle diameter high")
    return container


def _mesh_container(r: _Reader, diameter: float) -> Container:
    """A user's mesh: its size follows from the file (in container.units), its walls are mesh walls."""
    for key in ("side_in_diameters", "diameter_in_diameters", "height_in_diameters"):
        if key in r.table("container"):
            raise r.fail("container", key, f"'{key}' does not apply to a mesh: its size comes from the file",
                         f"remove '{key}'")
    if r.get("container", "walls", "mesh") != "mesh":
        raise r.fail("container", "walls", "a container given as a mesh file has mesh walls",
                     "remove 'walls' or set walls = \"mesh\"")
    file = r.get("container", "file", required=True)
    units = r.choice("container", "units", tuple(MESH_UNITS), "m")
    path = Path(file) if Path(file).is_absolute() else r.path.parent / file
    mesh = load_user_mesh(path, units, diameter,
                          lambda key: locate(r.path, r.line_of("container", key), f"container.{key}"))
    width = 2.0 * float(np.hypot(mesh.points[:, 0], mesh.points[:, 1]).max())
    return Container("mesh", width / diameter, float(mesh.points[:, 2].max()) / diameter, walls="mesh",
                     mesh=mesh, mesh_file=str(file))


# The floor's default lowering speed [m/s]: a 1 mm drop takes 0.1 s, a few hundred contact times
# (0.2-0.3 ms, `contactnet check`), so the bed follows it quasi-statically.
DEFAULT_FLOOR_SPEED = 0.01


def _settlement(r: _Reader, container: Container, effects: frozenset[str]) -> Settlement | None:
    """The [settlement] step (model.Settlement), or None without that section."""
    if "settlement" not in r.data:
        return None
    r.table("settlement")
    drop = float(r.positive("settlement", "floor_drop_in_diameters", required=True))
    if drop > MAX_FLOOR_DROP_IN_DIAMETERS:
        raise r.fail("settlement", "floor_drop_in_diameters",
                     f"'floor_drop_in_diameters' = {drop:g} lowers the floor by more than "
                     f"{MAX_FLOOR_DROP_IN_DIAMETERS:g} diameters: that discharges the bed instead of settling it",
                     "a few tenths of a diameter make the bed slide along the whole wall: use e.g. 0.5")
    speed = float(r.positive("settlement", "floor_speed", DEFAULT_FLOOR_SPEED))
    if speed > MAX_FLOOR_SPEED:
        raise r.fail("settlement", "floor_speed",
                     f"'floor_speed' = {speed:g} m/s is faster than {MAX_FLOOR_SPEED:g} m/s: the bed would fall "
                     "off the floor instead of following it",
                     f"use a quasi-static speed, e.g. floor_speed = {DEFAULT_FLOOR_SPEED:g}")
    if container.shape == "mesh":
        raise r.fail("settlement", None, "a settlement step lowers the floor of a generated cuboid or cylinder; "
                     f"a user's mesh ({container.mesh_file}) has its floor built into its walls",
                     "use container.shape = \"cylinder\" or \"cuboid\" with walls = \"mesh\", or remove [settlement]")
    if not container.mesh_walls:
        raise r.fail("settlement", None, "a settlement step moves the floor as a mesh (LIGGGHTS fix move/mesh), "
                     "and the wall loads it is for need mesh walls", "set container.walls = \"mesh\"")
    for effect in ("gravity", "walls"):
        if effect not in effects:
            raise r.fail("settlement", None, f"a settlement step needs the {effect} effect: the bed follows the "
                         "lowered floor under its weight", f"add \"{effect}\" to effects.enabled, or remove [settlement]")
    return Settlement(drop, speed)


def _filling(r: _Reader, container: Container) -> Filling:
    method = r.choice("filling", "method", FILLING_METHODS)
    filling = Filling(
        method=method,
        # one by one on the axis needs each sphere out of the inlet before the next: a low rate
        rate=float(r.positive("filling", "rate", 250.0 if method == "centric" else 2000.0)),
        drop_height_in_diameters=float(r.positive("filling", "drop_height_in_diameters",
                                                  container.height_in_diameters - 1.0)),
        initial_speed=float(r.positive("filling", "initial_speed", 0.0 if method == "in_volume" else 0.5,
                                       allow_zero=True)),
        stream_fraction=float(r.positive("filling", "stream_fraction", 0.8)),
        fill_height_in_diameters=float(r.positive("filling", "fill_height_in_diameters",
                                                  container.height_in_diameters - 0.5)),
    )
    if filling.stream_fraction > 1.0:
        raise r.fail("filling", "stream_fraction", f"'stream_fraction' = {filling.stream_fraction} exceeds 1",
                     "give the fraction of the cross-section the stream covers, in (0, 1]")
    # the height that matters for the method: where its spheres are created
    used = "fill_height_in_diameters" if method == "in_volume" else "drop_height_in_diameters"
    for key, value in (("drop_height_in_diameters", filling.drop_height_in_diameters),
                       ("fill_height_in_diameters", filling.fill_height_in_diameters)):
        if value > container.height_in_diameters:
            raise r.fail("filling", key, f"'{key}' = {value} is above the container top "
                         f"(height_in_diameters = {container.height_in_diameters})",
                         f"lower {key} or raise container.height_in_diameters")
        if key == used and value < MIN_HEIGHT_IN_DIAMETERS and key not in r.table("filling"):
            # the user wrote no height: the default follows the container's, which is too low for it
            raise r.fail("container", "height_in_diameters",
                         f"the default filling.{key} = {value:g} (from container.height_in_diameters = "
                         f"{container.height_in_diameters:g}) is below one particle diameter",
                         f"raise container.height_in_diameters, or give filling.{key} (at least "
                         f"{MIN_HEIGHT_IN_DIAMETERS:g}, at most the container height)")
        if key == used and value < MIN_HEIGHT_IN_DIAMETERS:
            raise r.fail("filling", key, f"'{key}' = {value} is below one particle diameter: a {method} "
                         "filling cannot create a sphere there without cutting the floor",
                         f"set {key} to at least {MIN_HEIGHT_IN_DIAMETERS:g} (and raise container.height_in_diameters "
                         "if needed)")
    return filling


def _contact(r: _Reader) -> Contact:
    return Contact(
        model=r.choice("contact", "model", CONTACT_MODELS, "kuwabara_kono"),
        effective_modulus=r.choice("contact", "effective_modulus", ("paper", "standard"), "standard"),
        limit_force=bool(r.get("contact", "limit_force", True)),
        restitution_speed=float(r.positive("contact", "restitution_speed", 1.0)),
    )


def _numerics(r: _Reader) -> Numerics:
    has_dt = "timestep" in r.table("numerics")
    has_frac = "timestep_rayleigh_fraction" in r.table("numerics")
    if has_dt and has_frac:
        raise r.fail("numerics", "timestep", "give either 'timestep' (seconds) or 'timestep_rayleigh_fraction', not both",
                     "delete one of the two keys")
    return Numerics(
        timestep=float(r.positive("numerics", "timestep")) if has_dt else None,
        timestep_rayleigh_fraction=(float(r.positive("numerics", "timestep_rayleigh_fraction", 0.15))
                                    if not has_dt else None),
        skin_in_diameters=float(r.positive("numerics", "skin_in_diameters", 0.25)),
        settle_max_speed=float(r.positive("numerics", "settle_max_speed", 0.01)),
        settle_kinetic_energy=(float(r.positive("numerics", "settle_kinetic_energy"))
                               if "settle_kinetic_energy" in r.table("numerics") else None),
        check_interval=float(r.positive("numerics", "check_interval", 0.02)),
        max_time=float(r.positive("numerics", "max_time", 10.0)),
        allow_unstable_timestep=bool(r.get("numerics", "allow_unstable_timestep", False)),
    )


def _effects(r: _Reader, particles: Particles) -> frozenset[str]:
    effects = frozenset(r.names("effects", "enabled", ["gravity", "walls", "friction"], EFFECTS, "effect"))
    if "rolling_resistance" in effects and particles.rolling_friction <= 0.0:
        raise r.fail("particles", "rolling_friction", "effect 'rolling_resistance' is enabled but "
                     "particles.rolling_friction is 0", "give particles.rolling_friction > 0 (e.g. 0.05)")
    if "tangential_damping" in effects and "friction" not in effects:
        raise r.fail("effects", "enabled", "'tangential_damping' needs the 'friction' effect (the tangential spring)",
                     "add 'friction' to effects.enabled or remove 'tangential_damping'")
    return effects


def _output(r: _Reader) -> Output:
    dumps = r.names("output", "dumps", ["atoms", "pairs"], DUMP_KINDS, "dump")
    if not dumps:
        raise r.fail("output", "dumps", "'dumps' = [] asks for no dump: the run would leave nothing to analyse",
                     f"list at least one of {', '.join(DUMP_KINDS)} (e.g. dumps = [\"atoms\", \"pairs\"])")
    return Output(dumps=tuple(dumps),
                  every=float(r.positive("output", "every")) if "every" in r.table("output") else None,
                  vtk=bool(r.get("output", "vtk", False)))


def _check_sizes_fit(case: Case, r: _Reader) -> None:
    """The largest particle of a mixture must be smaller than the container's width and height."""
    if case.mixture is None:
        return
    d, c = case.particles.diameter, case.container
    for t in case.mixture.types:
        section = "particles" if "types" not in r.data else f"types.{t.name}"
        key = "diameter" if section != "particles" and "diameter" in r.data["types"][t.name] else "size"
        for label, in_diameters in (("width", c.width_in_diameters), ("height", c.height_in_diameters)):
            if t.size.largest >= in_diameters * d:
                raise r.fail(section, key, f"particles of type {t.name!r} reach {t.size.largest:g} m, not smaller "
                             f"than the container's {label} of {in_diameters:g} x particles.diameter = {in_diameters * d:g} m",
                             "give smaller sizes (a lower maximum) or a larger container")


def _check_capacity(case: Case, r: _Reader) -> None:
    most = capacity(case)
    if case.particles.count > most:
        raise r.fail("particles", "count",
                     f"the container cannot hold {case.particles.count} particles: at a packing fraction of "
                     f"{RANDOM_CLOSE_PACKING} the largest count that fits is {most}",
                     "lower particles.count or enlarge the container (height_in_diameters)")
    if case.filling.method == "in_volume":
        d = case.particles.diameter
        region = case.container.base_area(d) * case.filling.fill_height_in_diameters * d
        # random sequential insertion without overlap jams near a volume fraction of 0.38
        most_in_region = int(region * 0.3 / mean_particle_volume(case))
        if case.particles.count > most_in_region:
            raise r.fail("filling", "fill_height_in_diameters",
                         f"in-volume insertion places particles at random without overlap; above a volume "
                         f"fraction of about 0.3 it fails. The region holds at most {most_in_region} of the "
                         f"{case.particles.count} requested",
                         "raise filling.fill_height_in_diameters (and container.height_in_diameters) or lower the count")


# Case.replace reads edited case text with parse_case (see case.model.TEXT_READER)
TEXT_READER[:] = [parse_case]
