"""The study grid: `--vary` specs parsed into axes, expanded into points, applied to a Case.

A point is a mapping of varied parameter names to values. Applying it to a case gives the
case that point runs (time step as a fraction of its own Rayleigh time, Young's modulus
scaled with the damping rescaled to keep the restitution, contact model, seed) together
with the facts the outputs must flag (a time step above the stability limit).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass, replace
from typing import Any

from contactnet.case import CONTACT_MODELS, Case
from contactnet.errors import ContactnetError
from contactnet.physics.parameters import CaseParameters, derive, largest_impact_speed
# the stiffness scaling is physics; the study re-exports it under its old names
from contactnet.physics.stiffness_scaling import damping_for_restitution, scale_stiffness  # noqa: F401

# The parameters a study can vary, in the order they appear in labels and tables.
PARAMETERS: tuple[str, ...] = ("timestep", "stiffness", "model", "seed")
PARAMETER_HELP = {
    "timestep": "time step as a fraction of the Rayleigh time (positive numbers)",
    "stiffness": "factor on Young's modulus, damping rescaled to keep the restitution (positive numbers)",
    "model": f"contact model ({', '.join(CONTACT_MODELS)})",
    "seed": "random seed of the filling (positive integers)",
}
VARY_EXAMPLE = "--vary timestep=0.02,0.05,0.1"

Point = dict[str, Any]


@dataclass(frozen=True)
class Axis:
    """One varied parameter and its values, in the order the user gave them."""

    name: str
    values: tuple[Any, ...]


def _vary_error(spec: str, what: str, fix: str) -> ContactnetError:
    return ContactnetError(what, f"--vary {spec!r}", fix)


def _parse_value(name: str, text: str, spec: str) -> Any:
    """One value of an axis, checked for its parameter's type and range."""
    if name == "model":
        if text not in CONTACT_MODELS:
            raise _vary_error(spec, f"unknown contact model {text!r}",
                              f"use one of: {', '.join(CONTACT_MODELS)}")
        return text
    try:
        value = int(text) if name == "seed" else float(text)
    except ValueError:
        kind = "a positive integer" if name == "seed" else "a positive number"
        raise _vary_error(spec, f"{name} value {text!r} is not numeric",
                          f"give {name} values as {kind}, e.g. {VARY_EXAMPLE}") from None
    if not math.isfinite(value) or value <= 0:
        raise _vary_error(spec, f"{name} value {text!r} must be finite and > 0",
                          f"give {name} values > 0: {PARAMETER_HELP[name]}")
    return value


def parse_vary(spec: str) -> Axis:
    """Parse one `NAME=v1,v2,...` spec into an Axis, refusing unknown names, empty lists,
    non-numeric or non-positive numbers and repeated values with a ContactnetError."""
    if "=" not in spec:
        raise _vary_error(spec, "a --vary spec must be NAME=VALUE[,VALUE...]",
                          f"for example {VARY_EXAMPLE}; parameters: {', '.join(PARAMETERS)}")
    name, _, rest = spec.partition("=")
    name = name.strip()
    if "." in name:
        # a case key: the study varies numerics and models, not the scene (a mixture's friction
        # is a matrix over its types that one number cannot stand for)
        raise _vary_error(spec, f"{name!r} is a key of the case file, not a study parameter",
                          "change it in the case file and run a study of each case (a mixture's frictions "
                          "are the [friction] table, one per pair of types); study parameters: "
                          + ", ".join(PARAMETERS))
    if name not in PARAMETERS:
        raise _vary_error(spec, f"unknown study parameter {name!r}",
                          "parameters: " + "; ".join(f"{p}: {PARAMETER_HELP[p]}" for p in PARAMETERS))
    items = [t.strip() for t in rest.split(",")]
    if not rest.strip() or any(not t for t in items):
        raise _vary_error(spec, f"empty value in the list for {name!r}",
                          f"give a comma-separated list without empty entries, e.g. {VARY_EXAMPLE}")
    values = tuple(_parse_value(name, t, spec) for t in items)
    if len(set(values)) != len(values):
        raise _vary_error(spec, f"repeated value in the list for {name!r}", "give each value once")
    return Axis(name, values)


def build_axes(specs: list[str]) -> list[Axis]:
    """Parse every --vary spec; one parameter may be varied by one flag only."""
    if not specs:
        raise ContactnetError("nothing to vary", "contactnet study",
                              f"give at least one --vary, e.g. {VARY_EXAMPLE}")
    axes = [parse_vary(s) for s in specs]
    names = [a.name for a in axes]
    for name in set(names):
        if names.count(name) > 1:
            raise ContactnetError(f"{name!r} is varied by more than one --vary flag", "contactnet study",
                                  f"merge them into one list: --vary {name}=a,b,c")
    return sorted(axes, key=lambda a: PARAMETERS.index(a.name))


def expand_grid(axes: list[Axis]) -> list[Point]:
    """Every combination of the axes' values (the Cartesian product), in a stable order."""
    return [dict(zip([a.name for a in axes], combo)) for combo in itertools.product(*(a.values for a in axes))]


def reference_setting(axes: list[Axis]) -> Point:
    """The most accurate setting of the study, seeds aside: the smallest time step, the
    unscaled stiffness (the stiffest value when 1 is not in the list) and the KK model."""
    ref: Point = {}
    for a in axes:
        if a.name == "timestep":
            ref[a.name] = min(a.values)
        elif a.name == "stiffness":
            ref[a.name] = 1.0 if 1.0 in a.values else max(a.values)
        elif a.name == "model":
            ref[a.name] = "kuwabara_kono" if "kuwabara_kono" in a.values else a.values[0]
    return ref


def setting_of(point: Point) -> Point:
    """The point without its seed: points differing only in seed share a setting."""
    return {k: v for k, v in point.items() if k != "seed"}


def point_label(point: Point) -> str:
    """Short human label such as 'dt=0.05 tR, E x0.1' (seed left out when the setting is meant)."""
    parts = []
    for name in PARAMETERS:
        if name not in point:
            continue
        v = point[name]
        if name == "timestep":
            parts.append(f"dt={v:g} tR")
        elif name == "stiffness":
            parts.append(f"E x{v:g}")
        elif name == "model":
            parts.append(str(v))
        else:
            parts.append(f"seed {v}")
    return ", ".join(parts) or "case as given"


def point_key(case_id: str, point: Point, engine: str, kind: str = "packing") -> str:
    """Stable 16-hex-digit key of a point: the same case identity (the runner gives the case's
    fingerprint, case_hash), varied values, engine and task kind always give the same key, so a
    rerun finds the folder of a finished point and a changed case finds none."""
    blob = json.dumps({"case": case_id, "point": {k: point[k] for k in sorted(point)},
                       "engine": engine, "kind": kind}, sort_keys=True)
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


# --------------------------------------------------------------------------- applying a point

@dataclass(frozen=True)
class PointCase:
    """The case one point runs, with the facts its outputs report."""

    case: Case
    above_limit: bool          # the time step exceeds physics.timestep_limit (run anyway)
    damping_factor: float      # factor applied to B (1 unless the stiffness was scaled)
    notes: tuple[str, ...]
    params: CaseParameters     # the derived numbers of `case` (its time step unchecked)


def apply_point(case: Case, point: Point) -> PointCase:
    """The case a point runs. The time step is a fraction of the point's own Rayleigh time
    (a softer material has a longer t_R, so a fixed fraction is a longer step); a step above
    the stability limit is allowed (numerics.allow_unstable_timestep) and flagged."""
    notes: list[str] = []
    out = case
    damping = 1.0
    if "seed" in point:
        out = out.with_changes(seed=int(point["seed"]))
    if "model" in point:
        out = out.with_changes(contact=replace(out.contact, model=point["model"]))
        if point["model"] == "hertz_restitution" and out.contact.limit_force:
            # limitForce keeps model hertz from rebounding as slowly as Kuwabara-Kono
            # (physics.hertz_input_restitution); without it the model matches e exactly
            out = out.with_changes(contact=replace(out.contact, limit_force=False))
            notes.append("model hertz runs without limitForce, the only way it matches KK's e")
    if "stiffness" in point:
        s = float(point["stiffness"])
        v = largest_impact_speed(case)
        damping = damping_for_restitution(case, s, v)
        out = scale_stiffness(out, s, damping)
        if s != 1.0:
            notes.append(f"E x{s:g}, B x{damping:.4g} keeps e at {v:.3g} m/s; dt fraction of the scaled t_R")
    if "timestep" in point:
        out = out.with_changes(numerics=replace(out.numerics, timestep=None,
                                                timestep_rayleigh_fraction=float(point["timestep"]),
                                                allow_unstable_timestep=False))
    params = derive(out, check_timestep=False)
    above = params.timestep > params.timestep_limit.limit
    if above:
        out = out.with_changes(numerics=replace(out.numerics, allow_unstable_timestep=True))
        notes.append(f"above limit: dt = {params.timestep_rayleigh_fraction:.3g} t_R > "
                     f"{params.timestep_limit.limit / params.rayleigh_time:.3g} t_R")
    return PointCase(out, above, damping, tuple(notes), params)
