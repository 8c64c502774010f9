"""Standard errors of the network measures that respect the correlation of contacts (issue 13,
item 7): contacts of one particle share its place in the packing, so they are not independent
draws, and a bootstrap over contacts understates the noise.

Per-particle measures (mean q6, FCC and HCP fractions, Voronoi packing) are resampled by
particle: N particles drawn with replacement, each drawn particle counting once per draw.

A contact belongs to two particles, so contact measures are dyadic data (Fafchamps & Gubert
2007, Aronow, Samii & Assenova 2015): the variance of a sum Σ_c y_c is Σ over the pairs of
contacts that share a particle of y_c y_c', which is A - C with

    A = Σ_p (Σ_{c ∋ p} y_c)²   (each particle's contacts summed, squared)
    C = Σ_c y_c²

(A counts a contact with itself twice, once through each of its particles). A bootstrap gives
both: particle draws w_p (counts of N draws, variance 1) with contact weights
u_c = w_i + w_j - 1 have Var(Σ u_c y_c) = A, contact draws have C. The standard error of a
contact measure is sqrt(Var_particles - Var_contacts) over the same number of resamples
(clipped at 0). Independent contacts give A = 2C, so the error equals the contact bootstrap's;
a particle whose k contacts move together gives k times its variance. The band is the
estimate ± 1.96 standard errors.

The correlation can be negative too: a particle's contacts exclude each other sterically and
point apart, so the fabric of a particle varies less than that of k independent contacts. On
the settled 300-sphere LIGGGHTS bed (cases/smoke/cylinder_in_volume) the fabric components'
dyadic variance is 0.24-0.58 of the contact bootstrap's, the normal-force anisotropy's about 1
(2000 resamples). As a difference of two variances each known to sqrt(2/B), the dyadic one is
uncertain by about ±0.15 of the contact variance at the default B = 200, so a small one can
come out as 0 (clipped): a figure for a paper wants `--bootstrap 2000`.

From DELTA_FROM_CONTACTS contacts on, the same errors come from the delta method
(measure_noise_delta: the bootstraps linearised, one pass over the contacts instead of B).
"""

from __future__ import annotations

import itertools
import threading
import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np

from contactnet.analysis import measure_noise_delta
from contactnet.analysis.anisotropy import DENSITY_FLOOR, contact_anisotropy
from contactnet.analysis.contact_sums import (CONTACT_MEASURES, ContactColumns, contact_columns, janssen_of_sums,
                                              region_measures, safe_ratio)
from contactnet.parallel import run_chunks, stopping

Z_95 = 1.959964


@dataclass(frozen=True)
class Spread:
    """A measure, its standard error, and (contact measures) the contact bootstrap's error."""

    value: float
    se: float
    se_contacts: float | None = None

    def to_json(self) -> dict:
        def clean(v):
            return float(v) if v is not None and np.isfinite(v) else None
        band = [clean(self.value - Z_95 * self.se), clean(self.value + Z_95 * self.se)]
        out = {"value": clean(self.value), "se": clean(self.se), "band_95": band}
        if self.se_contacts is not None:
            out["se_contact_bootstrap"] = clean(self.se_contacts)
        return out


def _variance(samples: np.ndarray) -> np.ndarray:
    """Per column variance over the finite resamples (a resample can leave a region empty)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)     # a column with under two values is NaN
        return np.nanvar(samples, axis=0, ddof=1)


# weights of a batch of resamples are held at once: a few million numbers at most
BATCH_NUMBERS = 2_000_000


def _batches(resamples: int, size: int):
    step = max(1, BATCH_NUMBERS // max(size, 1))
    for start in range(0, resamples, step):
        yield min(step, resamples - start)


def _counts(rng: np.random.Generator, batch: int, n: int) -> np.ndarray:
    """(batch, n) integer counts of n draws with replacement among n, one row per resample."""
    picks = rng.integers(0, n, (batch, n)) + n * np.arange(batch)[:, None]
    return np.bincount(picks.ravel(), minlength=batch * n).reshape(batch, n)


def _draws(rng: np.random.Generator, batch: int, n: int) -> np.ndarray:
    """(batch, n) counts of n draws with replacement among n, one row per resample, as floats."""
    return _counts(rng, batch, n).astype(float)


# contacts per call of a compiled pass: a pass is taken in parts so that a stopped call waits
# for one part (~0.1 s for a block of 64 resamples at 2e5 contacts), and the parts add up in
# contact order to the same sums
CONTACT_PART = 200_000


class _Stopped(Exception):
    """The run_chunks call of this block was stopped (parallel.stopping)."""


# resamples per pass of the compiled sums over the contacts at most (measure_noise_kernels: 75 ms
# a resample one at a time, 19 ms in blocks of 64 on 900 000 contacts); their counts are held as
# bytes, (M + N) bytes a resample: 210 MB a block of 64 at a million particles, a block per thread
# (1 M analysis: peak RSS 2.23 GB against 2.21 GB before the blocks)
BLOCK = 64


def _compact(counts: np.ndarray) -> np.ndarray:
    """Counts as bytes, exactly (a count above 255 keeps 32 bits: it would take 256 of n draws
    on one item, which happens only for tiny n)."""
    return counts.astype(np.uint8 if counts.max(initial=0) <= 255 else np.int32)


def _draw_pairs(rng: np.random.Generator, resamples: int, n_particles: int, m: int):
    """(particle counts (N,), contact counts (M,)) of each resample as bytes (_compact), drawn
    in batches as dyadic_bootstrap always drew them (the batch sizes decide the random stream)."""
    for batch in _batches(resamples, max(m, n_particles)):
        particles, contacts = _counts(rng, batch, n_particles), _counts(rng, batch, m)
        for p, c in zip(particles, contacts):
            yield _compact(p), _compact(c)


def _blocked_samples(of_columns, index_i, index_j, n_particles: int, m: int, resamples: int,
                     seed: int, threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Resamples of the compiled statistic by particle and by contact, in blocks of at most
    BLOCK columns on both cores (parallel.run_chunks: the kernels release the GIL). The draws
    stay one stream: a block's draws are taken under a lock in block order, whichever thread
    takes them, so the samples are the same on any number of threads; the blocks are equal in
    size so that two threads finish together."""
    blocks = -(-resamples // BLOCK)
    size = -(-resamples // blocks)
    pairs = _draw_pairs(np.random.default_rng(seed), resamples, n_particles, m)
    lock = threading.Lock()
    order = itertools.count()

    def block(_chunk: int) -> tuple[int, np.ndarray, np.ndarray] | None:
        with lock:
            k = next(order)
            drawn = list(itertools.islice(pairs, size))
        by_particle = np.stack([p for p, _ in drawn], axis=1)
        by_contact = np.stack([c for _, c in drawn], axis=1)
        del drawn
        try:
            return k, of_columns(by_particle, index_i, index_j), of_columns(by_contact, None, None)
        except _Stopped:
            return None                 # the call was stopped: run_chunks raises its reason
    done = sorted(run_chunks(block, blocks, threads), key=lambda result: result[0])
    return np.concatenate([p for _, p, _ in done]), np.concatenate([c for _, _, c in done])


def dyadic_bootstrap(statistic: Callable[[np.ndarray], np.ndarray], index_i: np.ndarray, index_j: np.ndarray,
                     n_particles: int, resamples: int, seed: int,
                     threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors of `statistic(weights (B, M)) -> (B, K)` of M contacts between particles
    index_i, index_j: by particle (dyadic, module docstring) and by contact. A statistic with
    `of_columns(counts (n, T), index_i, index_j)` (the compiled one: weights as columns, by
    particle when indices are given) is evaluated on blocks of resamples on `threads` threads
    (default: the cores); the draws, and so the result, are the same either way."""
    index_i = np.asarray(index_i, dtype=np.int64)
    index_j = np.asarray(index_j, dtype=np.int64)
    m = len(index_i)
    of_columns = getattr(statistic, "of_columns", None)
    if of_columns is not None and resamples > 0:
        particle_samples, contact_samples = _blocked_samples(of_columns, index_i, index_j, n_particles, m,
                                                             resamples, seed, threads)
    else:
        rng = np.random.default_rng(seed)
        by_particle, by_contact = [], []
        for batch in _batches(resamples, max(m, n_particles)):
            w = _draws(rng, batch, n_particles)
            by_particle.append(statistic(w[:, index_i] + w[:, index_j] - 1.0))
            by_contact.append(statistic(_draws(rng, batch, m)))
        particle_samples, contact_samples = np.concatenate(by_particle), np.concatenate(by_contact)
    var_p, var_c = _variance(particle_samples), _variance(contact_samples)
    return np.sqrt(np.maximum(var_p - var_c, 0.0)), np.sqrt(var_c)


def particle_bootstrap(statistic: Callable[[np.ndarray], np.ndarray], n_particles: int, resamples: int,
                       seed: int) -> np.ndarray:
    """Standard errors of `statistic(weights (B, N)) -> (B, K)` of per-particle values, resampling particles."""
    rng = np.random.default_rng(seed)
    samples = [statistic(_draws(rng, batch, n_particles)) for batch in _batches(resamples, n_particles)]
    return np.sqrt(_variance(np.concatenate(samples)))


def weighted_mean(values: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Σ w v / Σ w for each row of weights (B, N): (B,), NaN where the weights sum to nothing."""
    return safe_ratio(weights @ values, weights.sum(axis=1))


# Up to this many contacts the resamples' sums are numpy matrix products (_numpy_sums), above the
# compiled loops: the figures are in _numpy_sums' docstring.
SMALL_CONTACTS = 20_000


# From this many contacts network_noise takes the delta method's errors (measure_noise_delta),
# below it the bootstraps', where their cost is under a second. Measured (network_noise at
# B = 200 on tests/test_measure_noise_delta.py's network, 3 regions, 4 layers, best of 3, load
# 1.1-1.4 on 2 cores): 69 000 contacts 0.37 s wall (0.60 s CPU) by bootstrap, 0.07 s by the
# delta method; 153 000: 0.77 s (1.26 s CPU) / 0.14 s; 287 000: 1.39 s (2.33 s CPU) / 0.27 s.
# The paper's 3000-sphere beds (~7000 contacts) stay on the bootstrap.
DELTA_FROM_CONTACTS = 150_000


def _kernels():
    """The compiled sums of the resamples (numba imported at first use, not when contactnet is)."""
    from contactnet.analysis import measure_noise_kernels
    return measure_noise_kernels


def _contact_statistic(regions: dict[str, np.ndarray], normals, normal_force, tangential, terms,
                       layer: np.ndarray, n_layers: int) -> Callable[[np.ndarray], np.ndarray]:
    """_statistic_of the contacts' ContactColumns (contact_columns takes these arguments)."""
    return _statistic_of(contact_columns(regions, normals, normal_force, tangential, terms, layer, n_layers))


def _statistic_of(contacts: ContactColumns) -> Callable[[np.ndarray], np.ndarray]:
    """The contact measures of every region and Janssen's K of every layer, as one row per
    row of contact weights (B, M). The weighted sums are compiled loops (measure_noise_kernels),
    up to SMALL_CONTACTS contacts numpy's matrix products (_numpy_sums: the same sums in another
    order); the measures come from them by the formulas of anisotropy and networks."""
    member, nn, ftn, flat, fn, layer, n_layers = (contacts.member, contacts.nn, contacts.ftn, contacts.terms,
                                                  contacts.fn, contacts.layer, contacts.n_layers)
    empty = ~member.any(axis=0)
    r = member.shape[1]
    small = len(fn) <= SMALL_CONTACTS
    if small:
        numpy_linear, numpy_density = _numpy_sums(member, nn, fn, ftn, flat, layer, n_layers)
    else:
        kernels = _kernels()
    no_index = np.zeros(0, dtype=np.int64)

    def compiled_sums(columns, index_i, index_j):
        """(linear_sums(b), density_sums(u, a_c, mean)) of the compiled loops for the resamples
        of columns (n, b), in the (R, b, ...) layout the measures take."""
        by_particle = index_i is not None
        i, j = (index_i, index_j) if by_particle else (no_index, no_index)
        b = columns.shape[1]

        def in_parts(kernel, *arrays) -> None:
            # the pass in parts of CONTACT_PART contacts: a stopped run_chunks call (Ctrl-C)
            # waits for one part, not for the pass; the sums come out the same
            for first in range(0, len(fn), CONTACT_PART):
                if stopping():
                    raise _Stopped
                kernel(columns, i, j, by_particle, *arrays[:-1], first, min(first + CONTACT_PART, len(fn)),
                       *arrays[-1])

        def linear_sums(_u, _b):
            total, s_fn = np.zeros((r, b)), np.zeros((r, b))
            s_nn, s_terms = np.zeros((r, 9, b)), np.zeros((r, 9, b))
            layers = np.zeros((3, n_layers, b))
            in_parts(kernels.linear_sums, member, nn, fn, flat, layer, (total, s_nn, s_fn, s_terms, layers))
            return total, s_nn.transpose(0, 2, 1), s_fn, s_terms.transpose(0, 2, 1), layers.transpose(0, 2, 1)

        def density_sums(_u, a_c, mean):
            s_chi_n, s_chi_t, s_strong = (np.zeros((r, 9, b)) for _ in range(3))
            in_parts(kernels.density_sums, member, nn, fn, ftn, flat, np.ascontiguousarray(a_c.transpose(0, 2, 1)),
                     np.ascontiguousarray(mean), (s_chi_n, s_chi_t, s_strong))
            return s_chi_n.transpose(0, 2, 1), s_chi_t.transpose(0, 2, 1), s_strong.transpose(0, 2, 1)
        return linear_sums, density_sums

    def measures(u, b, linear_sums, density_sums) -> np.ndarray:
        total, s_nn, s_fn, s_terms, layers = linear_sums(u, b)
        a_c = np.stack([contact_anisotropy(total[k], s_nn[k]).reshape(b, 9) for k in range(r)]) if r else s_nn
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = s_fn / total
        s_chi_n, s_chi_t, s_strong = density_sums(u, np.ascontiguousarray(a_c), mean)
        out = []
        for k in range(r):
            if empty[k]:
                out.append(np.full((b, len(CONTACT_MEASURES)), np.nan))
                continue
            out.append(region_measures(total[k], s_nn[k], s_terms[k], s_chi_n[k], s_chi_t[k], s_strong[k]))
        out.append(janssen_of_sums(layers) if n_layers else np.zeros((b, 0)))
        return np.concatenate(out, axis=1)

    def statistic(u: np.ndarray) -> np.ndarray:
        u = np.ascontiguousarray(u, dtype=float)
        if small:
            return measures(u, len(u), numpy_linear, numpy_density)
        return of_columns(np.ascontiguousarray(u.T), None, None)

    def of_columns(columns: np.ndarray, index_i: np.ndarray | None, index_j: np.ndarray | None) -> np.ndarray:
        return measures(None, columns.shape[1], *compiled_sums(columns, index_i, index_j))

    if not small:
        statistic.of_columns = of_columns
    return statistic


def _numpy_sums(member, nn, fn, ftn, terms, layer, n_layers):
    """The sums of measure_noise_kernels.linear_sums and density_sums as matrix products:
    (linear_sums(u, B), density_sums(u, a_c, mean)) returning the arrays the kernels fill.
    The linear sums are one product of u with the contacts' columns [1, nn, f_n, f⊗l] of each
    region and the layer diagonals; the density sums one product per region. Measured (a
    statistic of 200 resamples of the test network, 3 regions, 4 layers, loaded machine, best
    of 5; compiled after numba is loaded): 5807 contacts 0.24 s numpy (0.055 s with
    OPENBLAS_NUM_THREADS=1: the narrow products suffer from BLAS threads on busy cores) / 0.15 s
    compiled, 20 000 contacts 0.49 / 0.37 s: below the ~0.2 s share of numba's start-up
    (~1.2 s over six kernels) that the compiled path would add."""
    m, regions = member.shape
    inside = member.astype(float)
    columns = np.concatenate([np.ones((m, 1)), nn, fn[:, None], terms], axis=1)       # (M, 20)
    in_layer = np.zeros((m, n_layers))
    placed = np.flatnonzero(layer >= 0)
    in_layer[placed, layer[placed]] = 1.0
    diagonal = terms[:, [0, 4, 8]]
    linear = np.concatenate([(inside[:, :, None] * columns[:, None, :]).reshape(m, regions * 20),
                             (diagonal[:, :, None] * in_layer[:, None, :]).reshape(m, 3 * n_layers)], axis=1)
    forced = np.concatenate([fn[:, None] * nn, ftn], axis=1)                          # (M, 18)

    def linear_sums(u, b):
        sums = u @ linear
        per_region = sums[:, :regions * 20].reshape(b, regions, 20).transpose(1, 0, 2)
        layers = sums[:, regions * 20:].reshape(b, 3, n_layers).transpose(1, 0, 2)
        return (per_region[:, :, 0], per_region[:, :, 1:10], per_region[:, :, 10], per_region[:, :, 11:20],
                layers)

    def density_sums(u, a_c, mean):
        s_chi = np.empty((regions, len(u), 18))
        s_strong = np.empty((regions, len(u), 9))
        for k in range(regions):
            weight = u * inside[:, k]
            density = weight / np.maximum(1.0 + a_c[k] @ nn.T, DENSITY_FLOOR)
            s_chi[k] = density @ forced
            s_strong[k] = (weight * (fn[None, :] > mean[k][:, None])) @ terms
        return s_chi[:, :, :9], s_chi[:, :, 9:], s_strong
    return linear_sums, density_sums


@dataclass(frozen=True)
class NetworkNoise:
    """Standard errors of the network measures (module docstring): per region the contact
    measures, Janssen's K per stress layer, the bond order's mean q6 and FCC/HCP fractions, and
    per region the Voronoi packing fraction and mean local fraction."""

    resamples: int
    seed: int
    regions: dict[str, dict[str, Spread]]
    janssen_layers: list[Spread]
    bond_order: dict[str, Spread]
    voronoi: dict[str, dict[str, Spread]] | None
    delta: bool = False           # the delta method's errors (above DELTA_FROM_CONTACTS), not the bootstrap's

    def to_json(self) -> dict:
        def block(d: dict[str, Spread]) -> dict:
            return {k: v.to_json() for k, v in d.items()}
        method = ("delta method (influence functions, measure_noise_delta; no resamples): contact measures "
                  "sqrt(A - C) of the dyadic variance, per-particle measures over particles"
                  if self.delta else
                  "contact measures: particle (dyadic) bootstrap, sqrt(Var_particles - Var_contacts); "
                  "per-particle measures: bootstrap over particles")
        return {"method": method + "; band = value ± 1.96 se",
                "resamples": self.resamples, "seed": self.seed,
                "regions": {k: block(v) for k, v in self.regions.items()},
                "janssen_ratio_layers": [s.to_json() for s in self.janssen_layers],
                "bond_order": block(self.bond_order),
                "voronoi": None if self.voronoi is None else {k: block(v) for k, v in self.voronoi.items()}}


def network_noise(*, index_i: np.ndarray, index_j: np.ndarray, n_particles: int, normals: np.ndarray,
                  normal_force: np.ndarray, tangential: np.ndarray, terms: np.ndarray,
                  contact_regions: dict[str, np.ndarray], layer: np.ndarray, n_layers: int,
                  q6: np.ndarray, kind: np.ndarray, particle_regions: dict[str, np.ndarray] | None,
                  solid: np.ndarray | None, cell_volume: np.ndarray | None,
                  local_fraction: np.ndarray | None, resamples: int, seed: int) -> NetworkNoise:
    """Standard errors of every network measure of one frame: contacts (M,) between index_i and
    index_j with unit normals, normal forces, tangential forces (M, 3) and Love–Weber terms
    f ⊗ l (M, 3, 3); their regions (name -> (M,) bool) and stress layer (M,) (-1: none) of
    n_layers; per particle (N,) q6 and order kind, and the Voronoi solid and cell volumes and
    local fractions with the particles' regions (None without a Voronoi)."""
    contacts = contact_columns(contact_regions, normals, normal_force, tangential, terms, layer, n_layers)
    statistic = _statistic_of(contacts)
    m = len(index_i)
    ones = np.ones(m)
    value = statistic(ones[None, :])[0]
    delta = m >= DELTA_FROM_CONTACTS
    if m and resamples >= 2 and delta:
        se, se_c = measure_noise_delta.contact_errors(contacts, index_i, index_j, n_particles)
    elif m and resamples >= 2:
        se, se_c = dyadic_bootstrap(statistic, index_i, index_j, n_particles, resamples, seed)
    else:
        se = se_c = np.full(len(value), np.nan)
    spreads = [Spread(float(v), float(s), float(c)) for v, s, c in zip(value, se, se_c)]
    k = len(CONTACT_MEASURES)
    regions = {name: dict(zip(CONTACT_MEASURES, spreads[r * k:(r + 1) * k])) for r, name in enumerate(contact_regions)}
    layers = spreads[len(contact_regions) * k:]

    # each per-particle measure is a ratio Σ w a / Σ w b over the particles; a mean over the
    # particles of a set (b its 0/1 indicator) sums its weights, as the bootstrap always has
    # (a dot product adds in another order: the errors would move at rounding level)
    has = np.isfinite(q6).astype(float)
    numerators = [np.nan_to_num(q6) * has, (kind == "fcc") * has, (kind == "hcp") * has]
    denominators = [has, has, has]
    indicator = [True, True, True]
    particle_regions = particle_regions or {}
    with_voronoi = solid is not None and cell_volume is not None and local_fraction is not None
    for mask in ([mask.astype(float) for mask in particle_regions.values()] if with_voronoi else []):
        numerators += [mask * solid, mask * local_fraction]
        denominators += [mask * cell_volume, mask]
        indicator += [False, True]

    def particle_statistic(w: np.ndarray) -> np.ndarray:
        return np.column_stack([safe_ratio(w @ a, (w * b).sum(axis=1) if counted else w @ b)
                                for a, b, counted in zip(numerators, denominators, indicator)])

    p_value = particle_statistic(np.ones((1, n_particles)))[0]
    if n_particles and resamples >= 2 and delta:
        p_se = measure_noise_delta.ratio_errors(numerators, denominators)
    elif n_particles and resamples >= 2:
        p_se = particle_bootstrap(particle_statistic, n_particles, resamples, seed + 1)
    else:
        p_se = np.full(len(p_value), np.nan)
    p_spreads = [Spread(float(v), float(s)) for v, s in zip(p_value, p_se)]
    bond = dict(zip(("mean_q6", "fcc_fraction", "hcp_fraction"), p_spreads[:3]))
    voronoi = None
    if with_voronoi:
        voronoi = {name: {"packing_fraction": p_spreads[3 + 2 * r], "mean_local_fraction": p_spreads[4 + 2 * r]}
                   for r, name in enumerate(particle_regions)}
    return NetworkNoise(resamples, seed, regions, layers, bond, voronoi, delta)
