"""From a Case and its derived parameters to a LIGGGHTS deck (the "LIGGGHTS deck (Jinja)" arrow).

The numbers all come from `parameters.derive` (and through it from `physics`); this module
only decides which template blocks a case needs and formats the values. The templates live in
the top-level `liggghts_templates/` of the checkout (found relative to this file, which is how
the editable install of the README works); a wheel installs them as contactnet/liggghts_templates,
and the environment variable CONTACTNET_TEMPLATES points to edited copies.
"""

from __future__ import annotations

import functools
import hashlib
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import jinja2
import numpy as np

from contactnet import __version__ as _version
from contactnet.atomic import write_text_atomic
from contactnet.case import CONTACT_MODELS, CONTAINER_SHAPES, FILLING_METHODS, Case, key_location
from contactnet.engines.initial_set import InitialState, read_initial_state
from contactnet.engines.limits import check_run_limits
from contactnet.engines.liggghts.deck_values import DeckValueError, comment_text, deck_value, expression, refuse
from contactnet.errors import ContactnetError
from contactnet.user_cache import user_cache_dir
from contactnet.io.pair_keywords import INTEGER_KEYWORDS, PAIR_KEYWORD_COLUMNS, normalize_keywords
from contactnet.engines.liggghts.meshes import CONTAINER_MESH_NAME, container_mesh, deck_meshes, write_insertion_face
from contactnet.case.container_mesh import write_stl
from contactnet.physics import HERTZ_MODEL_MIN_RESTITUTION
from contactnet.physics.parameters import CaseParameters, centric_insert_every_steps, largest_diameter, output_every_steps
from contactnet.physics.runaway import run_limits
from contactnet.engines.run_folder import ATOM_COLUMNS, PAIR_KEYWORDS, POST_DIR

DECK_NAME = "in.deck"
INITIAL_DATA_NAME = "initial.data"
INSERTION_FACE_NAME = "insertion_face.stl"
TEMPLATES_ENV = "CONTACTNET_TEMPLATES"
# LIGGGHTS `model hertz` refuses these (global_properties.cpp, LIGGGHTS.md)
HERTZ_MIN_YOUNGS_MODULUS = 5e6
# ... and, in SI units, moduli above this one without `hard_particles yes` (global_properties.cpp:371,
# "youngsModulus <= 1e9 required for SI units"; checked with the Debian binary)
HARD_PARTICLES_YOUNGS_MODULUS = 1e9
HERTZ_RESTITUTION_RANGE = (HERTZ_MODEL_MIN_RESTITUTION, 1.0)
# insert/stream refuses a smaller normal velocity (LIGGGHTS.md)
STREAM_MIN_SPEED = 1e-3


@dataclass(frozen=True)
class RenderedDeck:
    """The deck text, every file written for it (deck, meshes, data file) and the number of
    particles the deck creates (the filling's count, or the initial state's)."""

    text: str
    path: Path
    particles: int
    files: list[Path] = field(default_factory=list)


def templates_dir() -> Path:
    """The directory of the Jinja templates: $CONTACTNET_TEMPLATES, else the checkout's
    liggghts_templates/ (two levels above the package: src/contactnet/), else the copy a wheel
    installs inside the package (pyproject maps it to contactnet/liggghts_templates)."""
    env = os.environ.get(TEMPLATES_ENV)
    candidates = [Path(env)] if env else []
    package = Path(__file__).resolve().parents[2]   # src/contactnet/engines/liggghts/deck.py
    candidates += [package.parents[1] / "liggghts_templates", package / "liggghts_templates"]
    for c in candidates:
        if (c / "base.deck.j2").is_file():
            return c
    raise ContactnetError("the LIGGGHTS deck templates were not found",
                          ", ".join(str(c) for c in candidates),
                          f"reinstall contactnet (pip install .) or set {TEMPLATES_ENV} "
                          "to a liggghts_templates directory")


def _g(value: float) -> str:
    """Numbers in decks: 12 significant digits, enough for forces equal to 1e-10 relative."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    if not math.isfinite(float(value)):
        # LIGGGHTS would read 'inf' or 'nan' as a word, not as a number
        raise refuse(value, "it is not a finite number")
    return f"{float(value):.12g}"


def _environment() -> jinja2.Environment:
    return _environment_for(templates_dir())


def _bytecode_cache() -> jinja2.BytecodeCache | None:
    """Compiled templates kept on disk (contactnet.user_cache): compiling the nine templates costs
    every run ~0.1-0.3 s. jinja2 checks each entry against its template's source; the folder is
    named by this module's source and the jinja2 version, since the environment's options
    (trim_blocks, finalize, filters, written here) shape the compiled code too."""
    folder = user_cache_dir("templates")
    if folder is None:
        return None
    producer = hashlib.sha256(Path(__file__).read_bytes() + jinja2.__version__.encode()).hexdigest()[:16]
    try:
        (folder / producer).mkdir(parents=True, exist_ok=True)
    except OSError:
        return None     # an unwritable home: the templates are compiled, as without a cache
    return jinja2.FileSystemBytecodeCache(str(folder / producer))


@functools.lru_cache(maxsize=4)
def _environment_for(directory: Path) -> jinja2.Environment:
    # one environment per template folder: its compiled templates serve every later deck of
    # the process (studies render many); auto_reload still picks up edited templates
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(directory)),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True, finalize=deck_value, bytecode_cache=_bytecode_cache())
    env.filters["g"] = _g
    env.filters["gs"] = lambda values: " ".join(_g(v) for v in values)
    env.filters["comment"] = comment_text
    env.filters["expression"] = expression
    return env


def _pair_dump_layout(compute: str = "pairs") -> tuple[str, str]:
    """The `c_<compute>[k]` columns of the pair (or wall-contact) dump and their whole-line format.

    Every pair/gran/local value is a double, so `%d` prints garbage (checked with this
    LIGGGHTS); `%.0f` prints ids exactly at any size, `%.16g` keeps the other values whole.
    """
    columns, formats = [], []
    for keyword in normalize_keywords(PAIR_KEYWORDS):     # LIGGGHTS's fixed column order
        for _ in PAIR_KEYWORD_COLUMNS[keyword]:
            columns.append(f"c_{compute}[{len(columns) + 1}]")
            formats.append("%.0f" if keyword in INTEGER_KEYWORDS else "%.16g")
    return " ".join(columns), " ".join(formats)


def _atom_format() -> str:
    return " ".join("%d" if c in ("id", "type") else "%.16g" for c in ATOM_COLUMNS)


def _check_hertz_restitution(case: Case, params: CaseParameters) -> None:
    where = key_location(case, "contact.model")
    for label, material in (("particles", case.particles.material), ("walls", case.walls.material)):
        if not material.youngs_modulus > HERTZ_MIN_YOUNGS_MODULUS or not math.isfinite(material.youngs_modulus):
            raise ContactnetError(
                f"LIGGGHTS 'model hertz' needs a finite youngs_modulus > {HERTZ_MIN_YOUNGS_MODULUS:g} Pa in SI "
                f"units; {label}.material has {material.youngs_modulus:g}", where,
                "use contact.model = \"kuwabara_kono\" or a stiffer (finite) material")
    lo, hi = HERTZ_RESTITUTION_RANGE
    for e in (params.hertz_restitution, params.hertz_restitution_wall):
        if e is None or not lo < e <= hi:
            raise ContactnetError(
                f"LIGGGHTS 'model hertz' needs a restitution in ({lo}, {hi}]; matching Kuwabara-Kono at "
                f"contact.restitution_speed = {case.contact.restitution_speed:g} m/s needs {e}", where,
                "choose another contact.restitution_speed or contact.model = \"kuwabara_kono\"")


def _header(case: Case, params: CaseParameters) -> list[str]:
    lines = []
    for law in (params.pair, params.wall):
        lines.append(f"{law.kind:4s}: E* = {law.E_star:.6g} Pa, R* = {law.R_star:.6g} m, M* = {law.M_star:.6g} kg, "
                     f"k = {law.k:.6g} N m^-3/2, c = {law.c:.6g} N s m^-3/2")
        lines.append(f"      kn_ij = {law.kn_ij:.6g}, kt_ij = {law.kt_ij:.6g}, gamman_ij = {law.gamman_ij:.6g}, "
                     f"gammat_ij = {law.gammat_ij:.6g}, friction = {law.friction:g}")
    lines.append(f"effective modulus formula: {case.contact.effective_modulus}; "
                 f"limitForce {'on' if case.contact.limit_force else 'off'}; effects: {', '.join(sorted(case.effects)) or 'none'}")
    if params.hertz_restitution is not None:
        pair_t, wall_t = params.hertz_restitution_target
        lines.append(f"model hertz coefficientRestitution pair {params.hertz_restitution:.6g}, wall "
                     f"{params.hertz_restitution_wall:.6g}: rebounds like Kuwabara-Kono ({pair_t:.4g}, {wall_t:.4g}) "
                     f"at {case.contact.restitution_speed:g} m/s")
    if case.mixture is not None:
        lines += params.classes.describe()
    lim = params.timestep_limit
    lines.append(f"t_R = {params.rayleigh_time:.6g} s, dt = {params.timestep:.6g} s = {params.timestep_rayleigh_fraction:.4f} t_R, "
                 f"stability limit {lim.limit:.6g} s = {lim.limit / params.rayleigh_time:.4f} t_R")
    lines.append(f"check every {params.check_every_steps} steps, at most {params.max_steps} steps, "
                 f"insertion {params.insertion_steps} steps")
    return lines


def _submodels(case: Case) -> str:
    """Tangential and rolling sub-models, shared by the pair style and the walls."""
    parts = ["tangential history" if case.has("friction") else "tangential no_history"]
    if case.has("rolling_resistance"):
        parts.append("rolling_friction cdt")
    return " ".join(parts)


def _model_keywords(case: Case) -> str:
    """Model keywords; on walls they must follow the wall arguments (LIGGGHTS.md)."""
    return (f"limitForce {'on' if case.contact.limit_force else 'off'} "
            f"tangential_damping {'on' if case.has('tangential_damping') else 'off'}")


def _matrix(pair_values, wall_values) -> str:
    """A peratomtypepair matrix, row-major over the K particle types and the wall type K + 1:
    (a, b) particle-particle, (a, K+1) = (K+1, a) particle-wall; (K+1, K+1) never occurs and
    takes the first wall value to stay valid. pair_values (K, K) and wall_values (K,), or one
    number each for a single type."""
    pair = np.atleast_2d(np.asarray(pair_values, float))
    wall = np.atleast_1d(np.asarray(wall_values, float))
    k = wall.size
    full = np.empty((k + 1, k + 1))
    full[:k, :k], full[:k, k], full[k, :k], full[k, k] = pair, wall, wall, wall[0]
    return " ".join(_g(v) for v in full.ravel())


def _law_matrix(params: CaseParameters, attr: str) -> str:
    """The matrix of one ContactLaw attribute over every class pair and class-wall contact."""
    return _matrix(params.laws.pair_array(attr), params.laws.wall_array(attr))


def _youngs(case: Case, params: CaseParameters) -> tuple[float, ...]:
    """youngsModulus per type (the classes, then the walls) for check/timestep/gran. A rigid wall
    cannot be written as inf: it gets the first class's modulus, which only affects that check
    (hertz/stiffness ignores it)."""
    e_p = [c.material.youngs_modulus for c in params.classes.classes]
    e_w = case.walls.material.youngs_modulus
    return (*e_p, e_w if math.isfinite(e_w) else e_p[0])


def _poisson(case: Case, params: CaseParameters) -> tuple[float, ...]:
    return (*(c.material.poisson_ratio for c in params.classes.classes), case.walls.material.poisson_ratio)


def _templates(params: CaseParameters, seeds: tuple[int, ...]) -> list[dict]:
    """One particletemplate/sphere per class: its fix ID, seed, type, density, radius and number
    fraction (a single class keeps the ID `pts` and the first seed of the decks before mixtures)."""
    classes = params.classes.classes
    template_seeds = (seeds[0],) + seeds[3:]
    return [{"id": "pts" if len(classes) == 1 else f"pts{c.atom_type}", "seed": template_seeds[k], "type": c.atom_type,
             "density": c.material.density, "radius": c.radius, "fraction": c.number_fraction}
            for k, c in enumerate(classes)]


def _centric_schedule(case: Case, params: CaseParameters) -> dict:
    """insert/rate/region inserts rate * insert_every * dt particles per event: make it one."""
    every = centric_insert_every_steps(case, params)
    return {"every": every, "rate": 1.0 / (every * params.timestep)}


# LIGGGHTS's smallest accepted seed; seeds up to it are spread apart before the prime search.
SMALL_SEED_LIMIT = 10000


def _is_prime(n: int) -> bool:
    if n < 2:
        return False
    return all(n % f for f in range(2, math.isqrt(n) + 1))


def _seeds(seed: int, count: int = 3) -> tuple[int, ...]:
    """Distinct seeds for the particle template, distribution and insertion generators (and,
    beyond three, the templates of further particle classes).

    LIGGGHTS refuses a seed that is not a prime > 10000 ("Random number generation: It is
    required that the random seed value is > 10000 and a prime number") and one above INT_MAX.
    A seed above 10000 starts the search for primes at itself, so seeds more than a prime gap
    apart (under 300 below 2e9; paper.SEED_STRIDE is 1000) give distinct generators. A small
    seed s starts at 10000 + 2000 s, so distinct small seeds do too (gaps near 2e7 are < 300).
    case.MAX_SEED keeps all three below INT_MAX, and the 26 of the most size classes (about 600
    numbers apart at 2e9) too.
    """
    out: list[int] = []
    seed = int(seed)
    n = seed if seed > SMALL_SEED_LIMIT else SMALL_SEED_LIMIT + 2000 * seed
    while len(out) < count:
        if _is_prime(n):
            out.append(n)
        n += 1
    return tuple(out)


def _data_file(case: Case, params: CaseParameters, initial: InitialState) -> str:
    """A read_data file (atom_style granular): Atoms `id type diameter density x y z`,
    Velocities `id vx vy vz omegax omegay omegaz` (column orders checked against LIGGGHTS 3.8.0)."""
    box = np.array(params.geometry.box, dtype=float)
    r = initial.radii
    margin = float(np.max(r)) if r.size else 0.0
    lo = np.minimum(box[:, 0], (initial.positions - r[:, None]).min(axis=0) - margin)
    hi = np.maximum(box[:, 1], (initial.positions + r[:, None]).max(axis=0) + margin)
    rho = case.particles.material.density
    out = [comment_text(f"contactnet initial state of case '{case.name}' from {initial.source}"), "",
           f"{initial.count} atoms", "2 atom types", ""]
    for axis, (a, b) in zip("xyz", zip(lo, hi)):
        out.append(f"{_g(a)} {_g(b)} {axis}lo {axis}hi")
    out += ["", "Atoms", ""]
    for i in range(initial.count):
        x, y, z = initial.positions[i]
        out.append(f"{int(initial.ids[i])} 1 {2.0 * r[i]:.17g} {rho:.17g} {x:.17g} {y:.17g} {z:.17g}")
    out += ["", "Velocities", ""]
    for i in range(initial.count):
        v, w = initial.velocities[i], initial.omegas[i]
        out.append(f"{int(initial.ids[i])} " + " ".join(f"{q:.17g}" for q in (*v, *w)))
    return "\n".join(out) + "\n"


def _settle_context(case: Case, params: CaseParameters, initial: InitialState | None) -> dict:
    """The settle criterion and runaway bounds of physics, as settle.j2 renders them: the same
    definitions the mini DEM evaluates."""
    limits = (run_limits(case, params) if initial is None else
              run_limits(case, params, initial.positions, initial.velocities, initial.radii, initial.omegas))
    insertion_end = 0.0 if initial is not None else params.insertion_steps * params.timestep
    return {"settle": limits.settle, "runaway": limits.runaway, "energy": limits.energy,
            "gravity": case.gravity if case.has("gravity") else 0.0,
            "settle_explanation": limits.settle.explain(insertion_end), "number": _g}


def render_deck(case: Case, params: CaseParameters, run_dir: str | Path,
                initial: str | Path | InitialState | None = None) -> RenderedDeck:
    """Write in.deck for a case into run_dir (with the insertion-face STL of a dispersed fill,
    or the read_data file of an initial state) and return its text and the files written.

    `initial` replaces the filling by the particles of a dump file: the deck creates exactly
    those particles with their velocities and spins, then runs the same settling loop.
    Every file is written to a temporary name and renamed. Nothing is written when the case
    is refused (engines.limits, the model hertz bounds, the initial set's checks, a deck value).
    """
    run_dir = Path(run_dir)
    _check_template_choices(case)
    check_run_limits(case, params)
    if case.contact.model == "hertz_restitution":
        _check_hertz_restitution(case, params)
    if initial is not None and not isinstance(initial, InitialState):
        initial = read_initial_state(initial, case, params.geometry)
    ctx = _context(case, params, initial)
    if initial is not None:
        ctx["initial"] = {"source": initial.source, "data_file": INITIAL_DATA_NAME, "count": initial.count}
        ctx["count"] = initial.count
    else:
        ctx.update(_filling_context(case, params))
    try:
        text = _environment().get_template("base.deck.j2").render(**ctx)
        (run_dir / POST_DIR).mkdir(parents=True, exist_ok=True)
        files = _write_side_files(case, params, run_dir, initial)
    except DeckValueError as exc:
        # the hook cannot know which case the value came from: say it here
        raise DeckValueError(exc.what, f"the deck of case {case.name!r} from {str(case.source or '<in memory>')!r}",
                             exc.fix) from None
    deck = run_dir / DECK_NAME
    write_text_atomic(deck, text)
    return RenderedDeck(text=text, path=deck, particles=ctx["count"], files=[deck] + files)


def _check_template_choices(case: Case) -> None:
    """The choices that name template blocks, for a Case built in memory that no reader checked."""
    for key, value, allowed in (("container.shape", case.container.shape, CONTAINER_SHAPES),
                                ("filling.method", case.filling.method, FILLING_METHODS),
                                ("contact.model", case.contact.model, CONTACT_MODELS)):
        if value not in allowed:
            raise ContactnetError(f"{key} = {value!r} is not one of {', '.join(allowed)}", key_location(case, key),
                                  f"use one of: {', '.join(repr(a) for a in allowed)}")


def _context(case: Case, params: CaseParameters, initial: InitialState | None) -> dict:
    """The template variables every deck has (the filling or initial set adds its own)."""
    geo = params.geometry
    pair_columns, pair_format = _pair_dump_layout()
    youngs = _youngs(case, params)
    k = params.classes.count
    seeds = _seeds(case.seed, 2 + k)
    return {
        "case": case, "params": params, "geometry": geo, "box": geo.box,
        "source": case.source or "<in memory>", "version": _version,
        "header": _header(case, params), "skin": params.skin,
        "youngs": youngs,
        "poisson": _poisson(case, params), "ntypes": k + 1, "wall_type": k + 1,
        "templates": _templates(params, seeds),
        "template_weights": " ".join(f"{t['id']} {_g(t['fraction'])}" for t in _templates(params, seeds)),
        "pairmatrix": lambda attr: _law_matrix(params, attr),
        "restitution_matrix": _matrix(params.hertz_restitution or 0.0, params.hertz_restitution_wall or 0.0),
        "soft_particles": min(youngs) < HERTZ_MIN_YOUNGS_MODULUS,
        "hard_particles": max(youngs) > HARD_PARTICLES_YOUNGS_MODULUS,
        "rolling_matrix": _matrix(np.full((k, k), case.particles.rolling_friction), np.full(k, case.particles.rolling_friction)),
        "normal_model": "hertz/stiffness" if case.contact.model == "kuwabara_kono" else "hertz",
        "submodels": _submodels(case), "model_keywords": _model_keywords(case),
        "seeds": seeds,
        "atom_columns": " ".join(ATOM_COLUMNS), "atom_format": _atom_format(),
        "pair_keywords": " ".join(PAIR_KEYWORDS), "pair_columns": pair_columns, "pair_format": pair_format,
        "wall_columns": _pair_dump_layout("wall_contacts")[0], "container_mesh": _container_mesh_context(case, params),
        "output_every": output_every_steps(case, params), "settlement": _settlement_context(case, params),
        "count": case.particles.count, "initial": None,
        **_settle_context(case, params, initial),
    }


def _container_mesh_context(case: Case, params: CaseParameters) -> dict | None:
    """What container_mesh.j2 says about the mesh walls (None with primitive walls)."""
    if not case.container.mesh_walls:
        return None
    what = (f"container mesh {case.container.mesh_file}" if case.container.shape == "mesh"
            else f"{case.container.shape} container generated as a mesh, open top, floor at z = 0")
    meshes = deck_meshes(case, params.geometry)
    return {"file": CONTAINER_MESH_NAME, "what": what,
            "triangles": int(container_mesh(case, params.geometry).triangles.shape[0]),
            "meshes": [{"id": m.fix_id, "file": m.file, "triangles": int(m.mesh.triangles.shape[0])} for m in meshes],
            "ids": " ".join(m.fix_id for m in meshes)}


def _settlement_context(case: Case, params: CaseParameters) -> dict | None:
    """The floor drop of settle.j2: how far [m], at what speed [m/s] and in how many steps (the
    speed adjusted by under one step's worth so that the floor stops exactly at the drop)."""
    s = case.settlement
    if s is None:
        return None
    drop = s.drop(case.particles.diameter)
    steps = max(1, round(s.drop_time(case.particles.diameter) / params.timestep))
    return {"drop": drop, "steps": steps, "speed": drop / (steps * params.timestep), "floor": "floor"}


# LIGGGHTS refuses an all_in insertion region whose Monte Carlo volume (the part where the
# largest sphere fits whole) is below the region's volume_limit, 1e-10 m³ by default whatever
# the particles' size (region.cpp, Region::volume_mc): the centric inlet of 2 mm spheres at
# 1000/s is 9.4e-11 m³ and stopped every such run with "Unable to calculate region volume".
# Where the region's volume is below VOLUME_LIMIT_MARGIN times the default (the Monte Carlo's
# error is a few per cent), the deck sets the limit to OWN_VOLUME_LIMIT_FRACTION of it, so only
# an empty region is refused; a region well above the default keeps it, and its deck (and the
# fingerprint of runs made with it) is unchanged.
LIGGGHTS_VOLUME_LIMIT = 1e-10
VOLUME_LIMIT_MARGIN = 2.0
OWN_VOLUME_LIMIT_FRACTION = 1e-3


def region_volume_limit(case: Case, params: CaseParameters) -> float | None:
    """The volume_limit an all_in insertion region (centric inlet, in-volume region) needs, or
    None where LIGGGHTS's default serves; refuses a region no largest particle fits in."""
    geometry = params.geometry
    volume = geometry.all_in_volume(largest_diameter(case) / 2.0)
    if volume <= 0.0:
        key = "filling.fill_height_in_diameters" if case.filling.method == "in_volume" else "filling.rate"
        raise ContactnetError(
            f"the {case.filling.method} insertion region ({geometry.insertion_shape}, half-width "
            f"{geometry.insertion_half_width:.4g} m, z {geometry.insertion_z[0]:.4g}-{geometry.insertion_z[1]:.4g} m) "
            f"has no room for a whole sphere of the largest diameter {largest_diameter(case):.4g} m",
            key_location(case, key), "make the region larger than the largest particle")
    return None if volume >= VOLUME_LIMIT_MARGIN * LIGGGHTS_VOLUME_LIMIT else OWN_VOLUME_LIMIT_FRACTION * volume


def _filling_context(case: Case, params: CaseParameters) -> dict:
    """The template variables of the case's filling method."""
    if case.filling.method == "centric":
        return {"centric": _centric_schedule(case, params), "region_volume_limit": region_volume_limit(case, params)}
    if case.filling.method == "in_volume":
        return {"region_volume_limit": region_volume_limit(case, params)}
    if case.filling.method == "dispersed":
        speed = case.filling.initial_speed
        if speed < STREAM_MIN_SPEED:
            raise ContactnetError(f"a dispersed stream needs filling.initial_speed >= {STREAM_MIN_SPEED} m/s "
                                  f"(LIGGGHTS insert/stream), got {speed:g}",
                                  key_location(case, "filling.initial_speed"),
                                  f"set filling.initial_speed to at least {STREAM_MIN_SPEED}")
        z_lo, z_hi = params.geometry.insertion_z
        # the face sits at the bottom of the insertion volume; LIGGGHTS extrudes it against the velocity
        return {"dispersed": {"face_file": INSERTION_FACE_NAME, "speed": speed, "extrude_length": z_hi - z_lo}}
    return {}


def _write_side_files(case: Case, params: CaseParameters, run_dir: Path,
                      initial: InitialState | None) -> list[Path]:
    """The files a deck reads besides itself: the container mesh, and the initial set's data file
    or a stream's face."""
    files = []
    if case.container.mesh_walls and case.has("walls"):
        # container.stl: the container as it ends, which the analysis reads; the deck's own
        # meshes beside it when they differ (a settlement step's walls and floor)
        files.append(write_stl(run_dir / CONTAINER_MESH_NAME, container_mesh(case, params.geometry)))
        if case.settlement is not None:
            files += [write_stl(run_dir / m.file, m.mesh) for m in deck_meshes(case, params.geometry)]
    return files + _filling_files(case, params, run_dir, initial)


def _filling_files(case: Case, params: CaseParameters, run_dir: Path, initial: InitialState | None) -> list[Path]:
    if initial is not None:
        data_path = run_dir / INITIAL_DATA_NAME
        write_text_atomic(data_path, _data_file(case, params, initial))
        return [data_path]
    if case.filling.method == "dispersed":
        geo = params.geometry
        face = run_dir / INSERTION_FACE_NAME
        write_insertion_face(face, geo.insertion_shape, geo.insertion_half_width, geo.insertion_z[0])
        return [face]
    return []
