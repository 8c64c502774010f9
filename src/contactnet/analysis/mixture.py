"""Analysis of mixtures: the contacts of each pair of particle types (how many, the partial
coordination numbers, the (φ, θ) map of their normals) and the segregation of sizes over the
height of the bed.

A frame is a mixture when its particles have more than one `type` or more than one size; the
types are the dump's `type` column (the particle classes of contactnet.case.classes: one type
per size of each particle type of the case).

Partial coordination: Z_ab is the mean number of contacts a particle of type a has with
particles of type b, Z_ab = c_ab / N_a for a != b and 2 c_aa / N_a for a = b (c: contacts,
N: particles), so that sum over a, b of (N_a / N) Z_ab is the mean coordination Z = 2 C / N.

Segregation: the mean diameter in bands of height, and the index
S = 2 (<z>_large - <z>_small) / (<z>_large + <z>_small) of the centre heights of the large
particles (diameter above the middle of the size range) and the small ones (Khakhar, McCarthy &
Ottino 1997): 0 when mixed, > 0 when the large ones rise (the Brazil-nut effect), < 0 when they
sink; with it the correlation coefficient of diameter and height.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from contactnet.analysis.contacts import ContactSet
from contactnet.analysis.projection import ContactMap, project
from contactnet.atomic import atomic_path
from contactnet.io.frames import AtomFrame

# Height bands of the segregation profile, in mean diameters: two hold ~ a few hundred spheres
# of a 3000-sphere bed (its mean over a band has a few % noise) and still resolve a bed of 15 d.
BAND_IN_DIAMETERS = 2.0
# Radii equal to this relative spread are one size (dumps print radii to 6-16 digits).
SAME_SIZE = 1e-9
MIXTURE_MAPS_FILE = "mixture_maps.npz"


def pair_name(a: int, b: int) -> str:
    """The name of a type pair, smaller type first ('1-2')."""
    return f"{min(a, b)}-{max(a, b)}"


@dataclass(frozen=True)
class TypePairs:
    """types: the types present (T,), ascending; particles: (T,) count of each; contacts: (T, T)
    symmetric count of contacts between types; partial_coordination: (T, T) Z_ab (module doc);
    maps: the (φ, θ) map of each type pair's contacts, by pair_name."""

    types: np.ndarray
    particles: np.ndarray
    contacts: np.ndarray
    partial_coordination: np.ndarray
    maps: dict[str, ContactMap]

    def to_json(self) -> dict:
        t = [int(x) for x in self.types]
        return {
            "types": t,
            "particles": {str(a): int(n) for a, n in zip(t, self.particles)},
            "contacts": {pair_name(a, b): int(self.contacts[i, j]) for i, a in enumerate(t)
                         for j, b in enumerate(t) if a <= b},
            "partial_coordination": {f"{a}-{b}": float(self.partial_coordination[i, j])
                                     for i, a in enumerate(t) for j, b in enumerate(t)},
            "partial_coordination_definition": "Z_ab = contacts of a type-a particle with type-b particles, "
                                               "mean over type-a particles (row a, column b)",
        }


def type_pairs(types: np.ndarray, contacts: ContactSet, normal_force: np.ndarray | None,
               bins_deg: float = 2.0) -> TypePairs:
    """Contact counts, partial coordination and maps by type pair; `types` (N,) of the atom frame
    the contacts index (index_i, index_j >= 0)."""
    types = np.asarray(types, np.int64)
    present = np.unique(types)
    slot = {int(t): k for k, t in enumerate(present)}
    n_types = len(present)
    particles = np.array([np.count_nonzero(types == t) for t in present])
    ti = np.array([slot[int(t)] for t in types[contacts.index_i]], np.int64).reshape(-1)
    tj = np.array([slot[int(t)] for t in types[contacts.index_j]], np.int64).reshape(-1)
    counts = np.zeros((n_types, n_types), np.int64)
    np.add.at(counts, (np.minimum(ti, tj), np.maximum(ti, tj)), 1)
    counts = counts + np.triu(counts, 1).T
    # a contact of two type-a particles counts for both ends
    ends = counts + np.diag(np.diag(counts))
    partial = ends / particles[:, None]
    maps = {}
    for a in range(n_types):
        for b in range(a, n_types):
            sel = (np.minimum(ti, tj) == a) & (np.maximum(ti, tj) == b)
            forces = None if normal_force is None else np.asarray(normal_force, float)[sel]
            maps[pair_name(int(present[a]), int(present[b]))] = project(contacts.normal[sel], forces, bins_deg)
    return TypePairs(present, particles, counts, partial, maps)


@dataclass(frozen=True)
class Segregation:
    """band_edges (B+1,) [m] of the height bands of the particle centres; mean_diameter (B,)
    [m] and particles (B,) in each (NaN where a band is empty); index: S of the module doc;
    correlation: Pearson's r of diameter and height; split_diameter [m]: larger is 'large'."""

    band_edges: np.ndarray
    mean_diameter: np.ndarray
    particles: np.ndarray
    index: float
    correlation: float
    split_diameter: float

    def to_json(self) -> dict:
        return {"band_edges_m": self.band_edges.tolist(),
                "mean_diameter_m": [None if not np.isfinite(v) else float(v) for v in self.mean_diameter],
                "particles": self.particles.astype(int).tolist(), "index": self.index,
                "correlation_diameter_height": self.correlation, "split_diameter_m": self.split_diameter,
                "definition": "S = 2 (<z>_large - <z>_small) / (<z>_large + <z>_small), large: diameter above "
                              "the middle of the size range; > 0 when the large particles rise"}


def segregation(positions: np.ndarray, radii: np.ndarray, band_in_diameters: float = BAND_IN_DIAMETERS) -> Segregation | None:
    """Segregation by size against height (module doc); None when every particle has one size."""
    z = np.asarray(positions, float)[:, 2]
    d = 2.0 * np.asarray(radii, float)
    if d.size == 0 or float(d.max() - d.min()) <= SAME_SIZE * float(d.max()):
        return None
    band = band_in_diameters * float(d.mean())
    lo, hi = float(z.min()), float(z.max())
    n_bands = max(1, int(np.ceil((hi - lo) / band)))
    edges = lo + band * np.arange(n_bands + 1)
    which = np.minimum(((z - lo) / band).astype(np.int64), n_bands - 1)
    counts = np.bincount(which, minlength=n_bands)
    sums = np.bincount(which, weights=d, minlength=n_bands)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    split = 0.5 * (float(d.min()) + float(d.max()))
    large, small = z[d > split].mean(), z[d <= split].mean()
    index = 2.0 * (large - small) / (large + small)
    correlation = float(np.corrcoef(d, z)[0, 1]) if np.std(z) > 0 else float("nan")
    return Segregation(edges, mean, counts, float(index), correlation, split)


@dataclass(frozen=True)
class MixtureMeasures:
    """The mixture analysis of one frame: by type pair (None with one type) and segregation
    (None with one size)."""

    pairs: TypePairs | None
    segregation: Segregation | None
    type_names: dict[int, str] | None = None

    def to_json(self) -> dict:
        names = None if self.type_names is None else {str(t): n for t, n in sorted(self.type_names.items())}
        return {"type_pairs": None if self.pairs is None else self.pairs.to_json(),
                "segregation": None if self.segregation is None else self.segregation.to_json(),
                "type_names": names}


def mixture_measures(atoms: AtomFrame, contacts: ContactSet, normal_force: np.ndarray | None,
                     bins_deg: float = 2.0, type_names: dict[int, str] | None = None) -> MixtureMeasures | None:
    """The mixture analysis of a frame, or None when it has one type and one size (or the
    contacts do not know their particles); type_names (the case's type of each dump type) label it."""
    types = atoms.columns.get("type")
    several = types is not None and len(np.unique(types)) > 1
    indexed = contacts.n == 0 or bool(np.all(contacts.index_i >= 0))
    pairs = type_pairs(types, contacts, normal_force, bins_deg) if several and indexed else None
    seg = segregation(atoms.positions, atoms.radii) if atoms.n else None
    if pairs is None and seg is None:
        return None
    return MixtureMeasures(pairs, seg, type_names)


def write_mixture_maps(path: Path, measures: MixtureMeasures) -> Path:
    """mixture_maps.npz: for each type pair 'a-b', its counts, P and force map ('a-b/P', ...)."""
    arrays = {}
    for name, cmap in (measures.pairs.maps.items() if measures.pairs is not None else ()):
        arrays.update({f"{name}/counts": cmap.counts, f"{name}/P": cmap.probability, f"{name}/force_map": cmap.force_map})
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    return Path(path)


def _label(pair: str, names: dict[int, str] | None) -> str:
    """'1-2' as '1-2 (small-large)' when the types have names."""
    if not names:
        return pair
    a, b = (int(t) for t in pair.split("-"))
    return f"{pair} ({names.get(a, a)}-{names.get(b, b)})"


def mixture_figure(measures: MixtureMeasures, out_stem: Path, footer: str = "") -> tuple[Path, ...]:
    """The figure of a mixture: the mean diameter over the height (with S), and the P map of each
    type pair; one file per FIGURE_FORMATS."""
    maps = measures.pairs.maps if measures.pairs is not None else {}
    panels = 1 + len(maps)
    # matplotlib (a second of imports) only where a figure is drawn: the pipeline imports this module
    import matplotlib.pyplot as plt

    from contactnet.analysis.plots import save_figure

    fig, axes = plt.subplots(1, panels, figsize=(4.2 * panels, 3.8), squeeze=False)
    ax = axes[0, 0]
    seg = measures.segregation
    if seg is not None:
        centres = 0.5 * (seg.band_edges[1:] + seg.band_edges[:-1])
        ax.plot(seg.mean_diameter * 1e3, centres * 1e3, "o-", color="k")
        ax.set_title(f"segregation S = {seg.index:+.3f}", fontsize=10)
    else:
        ax.text(0.5, 0.5, "one size", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlabel("mean diameter [mm]")
    ax.set_ylabel("height z [mm]")
    for k, (name, cmap) in enumerate(maps.items(), start=1):
        a = axes[0, k]
        extent = (0.0, 360.0, 180.0, 0.0)
        image = a.imshow(cmap.probability, extent=extent, aspect="auto", cmap="viridis")
        a.set_title(f"types {_label(name, measures.type_names)}: {cmap.total // 2} contacts", fontsize=10)
        a.set_xlabel("φ [deg]")
        a.set_ylabel("θ [deg]")
        fig.colorbar(image, ax=a, label="P")
    if footer:
        fig.text(0.01, 0.01, footer, fontsize=6)
    fig.tight_layout()
    return tuple(save_figure(fig, Path(out_stem)))
