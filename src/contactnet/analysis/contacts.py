"""Particle-particle contacts of one frame: from the solver's pair dump or found geometrically.

A `ContactSet` is what the projection and the statistics consume. It holds particle-particle
contacts only: contacts with walls and the floor are not part of the paper's map (eqs 7-10
map pairs of particles), and LIGGGHTS's pair/gran/local does not list them either.

Two sources:
- 'pairs': the solver's own contact list (a ContactFrame from compute pair/gran/local). The
  normal comes from the pair dump's own positions (pos_j - pos_i) when it has them, else from
  the atom frame's positions looked up by id; the overlap from `delta`, else from geometry.
- 'positions': eq 7, |xj - xi| <= Ri + Rj + tol, over a cell list (never O(N²)). `tol` is for
  print precision: a pair that touches in the solver can look a hair apart after positions
  were rounded on output. The default, DEFAULT_RELATIVE_TOLERANCE of the mean diameter, suits
  full-precision dumps; `print_precision_tolerance` gives the bound for %g-printed ones.

Normal force, by `force_from`: 'dump' takes |force_normal| of the pair dump; 'overlap' the
elastic Kuwabara-Kono term k δ^1.5 of physics.contact_law (as the paper computed forces from
overlaps with Hertz theory); 'auto' takes 'dump' when force_normal is present, else 'overlap'.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from contactnet.analysis.touching import touching_pairs
from contactnet.errors import ContactnetError
from contactnet.io.frames import AtomFrame, ContactFrame
from contactnet.physics import ContactLaw
from contactnet.physics.class_laws import ClassLaws

CONTACT_SOURCES = ("auto", "pairs", "positions")
FORCE_SOURCES = ("auto", "dump", "overlap")
# Full-precision dumps (%.17g) round a coordinate by ~1e-16 of it: 1e-6 of a diameter is
# generous for those and still far below the smallest physical overlap of a settled bed.
DEFAULT_RELATIVE_TOLERANCE = 1e-6


@dataclass(frozen=True)
class ContactSet:
    """Particle-particle contacts of one frame.

    id_i, id_j: (M,) int64 particle ids; index_i, index_j: (M,) indices into the atom frame
    (-1 when no atom frame was given); normal: (M, 3) unit vectors from i to j; overlap: (M,)
    [m] (positive when the spheres overlap); normal_force: (M,) magnitude [N] or NaN when no
    force could be had; source: 'pairs' or 'positions'; force_source: 'dump', 'overlap' or 'none'.
    """

    timestep: int
    id_i: np.ndarray
    id_j: np.ndarray
    index_i: np.ndarray
    index_j: np.ndarray
    normal: np.ndarray
    overlap: np.ndarray
    normal_force: np.ndarray
    source: str
    force_source: str
    tolerance: float | None = None     # absolute [m], geometric detection only

    @property
    def n(self) -> int:
        return int(self.id_i.shape[0])

    def pair_set(self) -> set[tuple[int, int]]:
        """The unordered id pairs, for comparing contact lists from different sources."""
        lo = np.minimum(self.id_i, self.id_j)
        hi = np.maximum(self.id_i, self.id_j)
        return set(zip(lo.tolist(), hi.tolist()))


def print_precision_tolerance(positions: np.ndarray, diameter: float, significant_digits: int = 6) -> float:
    """Tolerance relative to `diameter` that covers positions printed with `significant_digits`.

    %g with p digits rounds a coordinate of magnitude below 10^e (e = ceil(log10 max|x|)) by at
    most half a unit of its last digit, 0.5·10^(e-p); the distance between two such points is
    then off by at most 2·sqrt(3) times that (both ends, three axes).
    """
    largest = float(np.max(np.abs(positions))) if np.size(positions) else 0.0
    if largest == 0.0:
        return 0.0
    exponent = math.floor(math.log10(largest)) + 1
    half_unit = 0.5 * 10.0 ** (exponent - significant_digits)
    return 2.0 * math.sqrt(3.0) * half_unit / diameter


def _refuse_coincident(coincident: np.ndarray, id_i: np.ndarray, id_j: np.ndarray, where: str) -> None:
    """A contact between two particles at the same centre has no normal (it would be counted at
    an arbitrary direction): the dump is damaged, or a particle is in it twice."""
    if not np.any(coincident):
        return
    pairs = [f"{int(i)}-{int(j)}" for i, j in zip(id_i[coincident][:5], id_j[coincident][:5])]
    raise ContactnetError(f"{int(np.count_nonzero(coincident))} contact(s) join two particles at the same "
                          f"centre, which have no contact normal (ids {', '.join(pairs)})", where,
                          "check the dump: a particle written twice under two ids, or a damaged file; "
                          "regenerate it from the run")


def _zero_rows(vectors: np.ndarray) -> np.ndarray:
    """Which rows of (P, 3) are (0, 0, 0): the first column tested over every row, the other two
    only where it is 0 (1M particles: 4 ms against 32 ms for `~np.any(vectors != 0, axis=1)`,
    which builds a (P, 3) array of booleans and reduces it along its short axis)."""
    maybe = np.flatnonzero(vectors[:, 0] == 0.0)
    zero = np.zeros(len(vectors), dtype=bool)
    zero[maybe[(vectors[maybe, 1] == 0.0) & (vectors[maybe, 2] == 0.0)]] = True
    return zero


def _unit(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    length = np.linalg.norm(vectors, axis=1)
    safe = np.where(length > 0.0, length, 1.0)
    return vectors / safe[:, None], length


def _elastic_force(law: "ContactLaw | ClassLaws", overlap: np.ndarray, radius_i: np.ndarray | None,
                   radius_j: np.ndarray | None, atoms: AtomFrame | None = None,
                   index_i: np.ndarray | None = None, index_j: np.ndarray | None = None) -> np.ndarray:
    """k δ^1.5 of the law. One ContactLaw: its E* for every pair, k scaled as sqrt(R*) for
    unequal spheres (k = 4/3 E* sqrt(R*)). The ClassLaws of a mixture: each pair's own E*_ab
    and R*, by the atom types of its two particles (physics.class_laws)."""
    if isinstance(law, ClassLaws):
        types = atoms.columns.get("type") if atoms is not None else None
        if types is None or radius_i is None or index_i is None or index_j is None:
            raise ContactnetError("forces from overlaps in a mixture need each particle's type and radius",
                                  "the atom dump", "give the atom dump with its type and radius columns")
        types = np.asarray(types, dtype=np.int64)
        try:
            return law.elastic_force(types[index_i], types[index_j], overlap, radius_i, radius_j)
        except ValueError as exc:
            raise ContactnetError(str(exc), str(atoms.source or "the atom dump"),
                                  "analyse the dumps with the case of the run that wrote them") from None
    force = law.elastic_force(overlap)
    if radius_i is not None and radius_j is not None:
        r_star = radius_i * radius_j / (radius_i + radius_j)
        force = force * np.sqrt(r_star / law.R_star)
    return force


def _index_of(atoms: AtomFrame, ids: np.ndarray, where: str) -> np.ndarray:
    """Indices of `ids` in the atom frame; an id missing from it is a user error."""
    order = np.argsort(atoms.ids, kind="stable")
    sorted_ids = atoms.ids[order]
    pos = np.searchsorted(sorted_ids, ids)
    pos = np.clip(pos, 0, max(len(sorted_ids) - 1, 0))
    found = sorted_ids[pos] == ids if len(sorted_ids) else np.zeros(len(ids), bool)
    if not np.all(found):
        missing = np.unique(ids[~found])
        raise ContactnetError(
            f"{missing.size} particle id(s) of the contact dump are not in the atom frame "
            f"(e.g. {missing[:5].tolist()})",
            where,
            "give the atom dump of the same run and timestep as the pair dump")
    return order[pos]


def _choose_force_source(force_from: str, has_dump_force: bool, law: ContactLaw | None,
                         has_overlap: bool) -> str:
    if force_from not in FORCE_SOURCES:
        raise ContactnetError(f"unknown force source {force_from!r}", "--force-from",
                              f"choose one of {', '.join(FORCE_SOURCES)}")
    if force_from == "auto":
        if has_dump_force:
            return "dump"
        return "overlap" if (law is not None and has_overlap) else "none"
    if force_from == "dump" and not has_dump_force:
        raise ContactnetError("normal forces from the dump were asked for, but it has no force_normal",
                              "--force-from dump",
                              "add force_normal to the pair/gran/local keywords, or use --force-from overlap")
    if force_from == "overlap" and law is None:
        raise ContactnetError("forces from overlaps need a contact law (material)", "--force-from overlap",
                              "analyse a run folder (its case gives the material) or pass material=...")
    return force_from


def contacts_from_pairs(pairs: ContactFrame, atoms: AtomFrame | None = None, *,
                        force_from: str = "auto", law: "ContactLaw | ClassLaws | None" = None) -> ContactSet:
    """The solver's contact list as a ContactSet (source 'pairs').

    The normal is pos_j - pos_i from the pair dump when it carries positions, else from the
    atom frame by id; overlaps from `delta`, else Ri + Rj - |xj - xi| (needs the atom frame).
    """
    where = str(pairs.source or "<pair frame>")
    id_i = np.asarray(pairs.id_i, dtype=np.int64)
    id_j = np.asarray(pairs.id_j, dtype=np.int64)
    if atoms is not None:
        index_i, index_j = _index_of(atoms, id_i, where), _index_of(atoms, id_j, where)
    else:
        index_i = index_j = np.full(id_i.shape, -1, dtype=np.int64)
    if pairs.pos_i is not None and pairs.pos_j is not None:
        separation = np.asarray(pairs.pos_j, float) - np.asarray(pairs.pos_i, float)
    elif atoms is not None:
        separation = atoms.positions[index_j] - atoms.positions[index_i]
    else:
        raise ContactnetError("the pair dump has no positions and no atom frame was given", where,
                              "add 'pos' to the pair/gran/local keywords or give the atom dump too")
    normal, distance = _unit(separation)
    _refuse_coincident(distance == 0.0, id_i, id_j, where)
    radius_i = atoms.radii[index_i] if atoms is not None else None
    radius_j = atoms.radii[index_j] if atoms is not None else None
    if pairs.delta is not None:
        overlap = np.asarray(pairs.delta, dtype=np.float64)
    elif radius_i is not None:
        overlap = radius_i + radius_j - distance
    else:
        overlap = np.full(id_i.shape, np.nan)
    has_overlap = bool(np.all(np.isfinite(overlap)))
    source = _choose_force_source(force_from, pairs.force_normal is not None, law, has_overlap)
    if source == "dump":
        force = np.linalg.norm(np.asarray(pairs.force_normal, float), axis=1)
    elif source == "overlap":
        force = _elastic_force(law, overlap, radius_i, radius_j, atoms, index_i, index_j)
    else:
        force = np.full(id_i.shape, np.nan)
    return ContactSet(pairs.timestep, id_i, id_j, index_i, index_j, normal, overlap, force,
                      "pairs", source)


def detect_contacts(atoms: AtomFrame, *, relative_tolerance: float = DEFAULT_RELATIVE_TOLERANCE,
                    law: "ContactLaw | ClassLaws | None" = None, force_from: str = "auto") -> ContactSet:
    """Contacts found from positions (eq 7): |xj - xi| <= Ri + Rj + tol (source 'positions').

    tol = relative_tolerance × mean diameter. The pairs come from a compiled cell list
    (analysis.touching, on both cores) that tests each candidate against its own radii. Pairs
    have id_i < id_j and are ordered by (id_i, id_j). Forces can only come from overlaps here
    ('auto' means 'overlap' when a law is given, else none).
    """
    if force_from == "dump":
        raise ContactnetError("forces from the dump need the pair dump, not positions", "--force-from dump",
                              "give the pair dump too, or use --force-from overlap")
    positions = np.asarray(atoms.positions, dtype=np.float64)
    radii = np.asarray(atoms.radii, dtype=np.float64)
    tol = float(relative_tolerance) * (2.0 * float(np.mean(radii)) if radii.size else 0.0)
    # the pairs within reach in id order (id of a < id of b), with their normals and overlaps
    a, b, normal, overlap = touching_pairs(positions, radii, atoms.ids, tol)
    _refuse_coincident(_zero_rows(normal), atoms.ids[a], atoms.ids[b], str(atoms.source or "the atom dump"))
    source = _choose_force_source(force_from, False, law, True)
    force = _elastic_force(law, overlap, radii[a], radii[b], atoms, a, b) if source == "overlap" \
        else np.full(a.shape, np.nan)
    return ContactSet(atoms.timestep, atoms.ids[a].astype(np.int64), atoms.ids[b].astype(np.int64),
                      a, b, normal, overlap, force, "positions", source, tol)


def build_contacts(atoms: AtomFrame | None, pairs: ContactFrame | None, *, contacts_from: str = "auto",
                   force_from: str = "auto", law: "ContactLaw | ClassLaws | None" = None,
                   relative_tolerance: float = DEFAULT_RELATIVE_TOLERANCE) -> ContactSet:
    """Contacts from the chosen source: 'pairs' (the pair dump), 'positions' (geometry), or
    'auto' (the pair dump when there is one, else geometry)."""
    if contacts_from not in CONTACT_SOURCES:
        raise ContactnetError(f"unknown contact source {contacts_from!r}", "--contacts-from",
                              f"choose one of {', '.join(CONTACT_SOURCES)}")
    if contacts_from == "auto":
        contacts_from = "pairs" if pairs is not None else "positions"
    if contacts_from == "pairs":
        if pairs is None:
            raise ContactnetError("contacts from the pair dump were asked for, but none was given",
                                  "--contacts-from pairs", "give a pair/gran/local dump, or use --contacts-from positions")
        return contacts_from_pairs(pairs, atoms, force_from=force_from, law=law)
    if atoms is None:
        raise ContactnetError("geometric contact detection needs an atom dump", "--contacts-from positions",
                              "give a dump custom file with x y z and radius")
    return detect_contacts(atoms, relative_tolerance=relative_tolerance, law=law, force_from=force_from)
