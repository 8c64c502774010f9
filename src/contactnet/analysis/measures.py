"""The contact-network measures of one frame, for the whole bed, its bulk and its wall layer:
contact and force anisotropies with the stress–force–fabric check, the Love–Weber stress and
Janssen's K over the height, strong and weak networks, local bond order and the rotational
power spectrum of the normals, and (given the radii) the Voronoi local packing fraction.
Inputs are arrays, so that any contact source serves.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from contactnet.analysis.anisotropy import NetworkAnisotropy, network_anisotropy, sff_second_order, stress_force_fabric
from contactnet.analysis.measure_noise import NetworkNoise, network_noise
from contactnet.analysis.networks import ForceNetworks, force_networks
from contactnet.analysis.order import (NEIGHBOUR_CUTOFF_IN_DIAMETERS, BondOrder, PowerSpectrum, bond_order,
                                      neighbours_within, normal_power_spectrum)
from contactnet.analysis.regions import Region, base_area, bed_regions
from contactnet.analysis.stress import StressLayer, janssen_ratio, layer_profile, love_weber, principal
from contactnet.analysis.voronoi import VoronoiSummary, voronoi_summary
from contactnet.errors import ContactnetError

# the ordering of a flat wall reaches a few diameters into a packing (PHYSICS.md: "near a wall
# the density oscillates over a few diameters")
DEFAULT_WALL_LAYER_IN_DIAMETERS = 3.0
STRESS_LAYER_IN_DIAMETERS = 2.0


def _matrix(a: np.ndarray) -> list[list[float]]:
    return np.nan_to_num(a).tolist()


@dataclass(frozen=True)
class RegionMeasures:
    """The measures of one region of the bed."""

    region: str
    volume: float
    n_contacts: int
    anisotropy: NetworkAnisotropy
    stress: np.ndarray               # Love–Weber, directly summed [Pa]
    stress_principal: np.ndarray     # ascending [Pa]
    janssen_ratio: float
    stress_predicted: np.ndarray     # from the anisotropies (stress–force–fabric) [Pa]
    sff_difference: float            # max |predicted - direct| / mean direct stress; NaN when unstressed
    networks: ForceNetworks
    sff_check: dict[str, float] = field(default_factory=dict)   # the terms the relation neglects (sff_terms)

    def to_json(self) -> dict:
        def clean(v: float) -> float | None:
            return float(v) if np.isfinite(v) else None
        return {"region": self.region, "volume": self.volume, "n_contacts": self.n_contacts,
                "anisotropy": self.anisotropy.to_json(), "stress": _matrix(self.stress),
                "stress_principal": np.nan_to_num(self.stress_principal).tolist(),
                "janssen_ratio": clean(self.janssen_ratio), "stress_predicted": _matrix(self.stress_predicted),
                "stress_force_fabric_difference": clean(self.sff_difference),
                "stress_force_fabric_check": {k: clean(v) for k, v in self.sff_check.items()},
                "networks": self.networks.to_json()}


@dataclass(frozen=True)
class NetworkMeasures:
    """Every measure of one frame: per region, the stress profile, bond order and spectrum."""

    wall_layer: float
    regions: dict[str, RegionMeasures]
    bulk_contacts: np.ndarray        # (M,) bool: the contact's midpoint lies in the bulk
    stress_layers: list[StressLayer]
    order: BondOrder
    spectrum: PowerSpectrum
    notes: list[str] = field(default_factory=list)
    voronoi: VoronoiSummary | None = None
    voronoi_missing: str | None = None     # why there is no Voronoi packing (for the analysis's notes)
    noise: NetworkNoise | None = None

    def to_json(self) -> dict:
        return {"wall_layer": self.wall_layer, "regions": {k: v.to_json() for k, v in self.regions.items()},
                "stress_layers": [layer.to_json() for layer in self.stress_layers],
                "bond_order": self.order.to_json(), "normal_power_spectrum": self.spectrum.to_json(),
                "voronoi": self.voronoi.to_json() if self.voronoi is not None else None,
                "noise": self.noise.to_json() if self.noise is not None else None,
                "notes": list(self.notes)}


def _region_measures(region: Region, normals, normal_force, tangential, force_on_j, branch) -> RegionMeasures:
    inside = region.inside
    n = normals[inside]
    anisotropy = network_anisotropy(n, normal_force[inside], tangential[inside])
    volume = region.volume
    second = np.zeros((3, 3))
    lengths = np.linalg.norm(branch[inside], axis=1)
    if volume > 0.0 and inside.any():
        sigma = love_weber(force_on_j[inside], branch[inside], volume)
        mean_length = float(lengths.mean())
        predicted = stress_force_fabric(anisotropy, mean_length, volume)
        second = sff_second_order(anisotropy, mean_length, volume)
    else:
        sigma = predicted = np.zeros((3, 3))
    scale = float(np.trace(sigma) / 3.0)
    difference = float(np.max(np.abs(predicted - sigma)) / scale) if scale > 0.0 else float("nan")
    terms = np.einsum("ci,cj->cij", force_on_j[inside], branch[inside])
    return RegionMeasures(region.name, volume, int(inside.sum()), anisotropy, sigma,
                          principal(sigma)[0], janssen_ratio(sigma), predicted, difference,
                          force_networks(n, normal_force[inside], terms),
                          sff_terms(sigma, predicted, second, lengths))


def sff_terms(sigma: np.ndarray, predicted: np.ndarray, second: np.ndarray, lengths: np.ndarray) -> dict[str, float]:
    """The stress–force–fabric check against what the relation neglects, each as the largest
    component over the mean stress p = tr σ / 3 (anisotropy module docstring): the second-order
    term, the residual once it is added, σ's antisymmetric part and the branch lengths' largest
    relative departure from their mean (the relation takes every branch as l̄)."""
    p = float(np.trace(sigma) / 3.0)
    if not p > 0.0:
        return {}
    mean_length = float(lengths.mean())
    return {"second_order_term": float(np.max(np.abs(second))) / p,
            "difference_with_second_order": float(np.max(np.abs(predicted + second - sigma))) / p,
            "antisymmetric_part": float(np.max(np.abs(0.5 * (sigma - sigma.T)))) / p,
            "branch_length_departure": float(np.max(np.abs(lengths - mean_length))) / mean_length}


def network_measures(*, positions: np.ndarray, normals: np.ndarray,
                     branch: np.ndarray, midpoints: np.ndarray, force_on_j: np.ndarray | None,
                     normal_force: np.ndarray, container: Any, bed_top: float, diameter: float,
                     wall_layer_in_diameters: float = DEFAULT_WALL_LAYER_IN_DIAMETERS,
                     radii: np.ndarray | None = None, index_i: np.ndarray | None = None,
                     index_j: np.ndarray | None = None, resamples: int = 0, seed: int = 1) -> NetworkMeasures:
    """All measures of one frame: particle centres (N, 3) and its M contacts' unit normals i -> j
    (M, 3), branch vectors (M, 3), midpoints (M, 3), the force on j from i (M, 3; None when only
    normal magnitudes are known, then f_n n is used and tangential measures are zero), normal
    force magnitudes (M,); the container geometry, the bed's top [m] and the mean diameter [m].
    Bond order uses the neighbours within NEIGHBOUR_CUTOFF_IN_DIAMETERS mean diameters. With the
    particles' radii (N,) the Voronoi packing is added; a Voronoi that cannot be had (library
    missing, centres outside the container) is a note, the other measures stay. With the
    contacts' particle indices index_i, index_j (M,) and resamples >= 2, every measure gets a
    standard error that respects the correlation of a particle's contacts (measure_noise)."""
    notes: list[str] = []
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    normal_force = np.nan_to_num(np.asarray(normal_force, dtype=float), nan=0.0)
    if force_on_j is None:
        force_on_j = normal_force[:, None] * normals
        notes.append("no force vectors in the data: stresses use the normal forces alone, a_t is 0")
    force_on_j = np.asarray(force_on_j, dtype=float).reshape(-1, 3)
    tangential = force_on_j - np.einsum("ci,ci->c", force_on_j, normals)[:, None] * normals
    if len(normals) == 0:
        notes.append("no contacts: every measure is zero")
    layer = wall_layer_in_diameters * diameter
    regions = bed_regions(midpoints, container, bed_top, layer)
    per_region = {name: _region_measures(region, normals, normal_force, tangential, force_on_j, branch)
                  for name, region in regions.items()}
    step = STRESS_LAYER_IN_DIAMETERS * diameter
    height = max(bed_top - container.floor_z, step)
    edges = container.floor_z + np.arange(0.0, height + step, step)
    layers = layer_profile(force_on_j, branch, midpoints, base_area(container), edges)
    cutoff = NEIGHBOUR_CUTOFF_IN_DIAMETERS * diameter
    positions = np.asarray(positions, dtype=float).reshape(-1, 3)
    order = bond_order(len(positions), *neighbours_within(positions, cutoff),
                       f"neighbours within {NEIGHBOUR_CUTOFF_IN_DIAMETERS:g} d")
    voronoi, missing = None, None
    if radii is not None and len(positions):
        try:
            voronoi = voronoi_summary(positions, radii, container, bed_top, layer)
        except ContactnetError as exc:
            missing = f"no Voronoi packing fraction: {exc.what} ({exc.fix})"
            notes.append(missing)
    noise = None
    if index_i is not None and index_j is not None and resamples >= 2:
        z = np.asarray(midpoints, dtype=float).reshape(-1, 3)[:, 2]
        in_layer = np.searchsorted(edges, z, side="right") - 1
        in_layer = np.where((in_layer >= 0) & (in_layer < len(layers)), in_layer, -1)
        particle_regions = voronoi.region_of if voronoi is not None else None
        noise = network_noise(
            index_i=index_i, index_j=index_j, n_particles=len(positions), normals=normals,
            normal_force=normal_force, tangential=tangential,
            terms=np.einsum("ci,cj->cij", force_on_j, branch), contact_regions={k: r.inside for k, r in regions.items()},
            layer=in_layer, n_layers=len(layers), q6=order.q6, kind=order.kind, particle_regions=particle_regions,
            solid=None if voronoi is None else voronoi.packing.solid_volume,
            cell_volume=None if voronoi is None else voronoi.packing.cell_volume,
            local_fraction=None if voronoi is None else voronoi.packing.local_fraction,
            resamples=resamples, seed=seed)
    return NetworkMeasures(layer, per_region, regions["bulk"].inside, layers, order,
                           normal_power_spectrum(normals), notes, voronoi, missing, noise)
