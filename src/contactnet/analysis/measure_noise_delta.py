"""The delta-method (infinitesimal jackknife) standard errors of the network measures: the
linearised version of measure_noise's bootstraps, one O(M) pass over the contacts instead of B
resamples of two passes each (measure_noise.network_noise uses it above DELTA_FROM_CONTACTS).

A measure T of contact weights u is, near u = 1, T(u) - T(1) ≈ Σ_c g_c (u_c - 1) with the
influence g_c = dT/du_c at u = 1. Under the particle bootstrap u_c = w_i + w_j - 1, w the counts
of N draws among N (Cov(w_p, w_q) = δ_pq - 1/N), so

    Var_particles = A = Σ_p (G_p - Ḡ)²,   G_p = Σ_{c ∋ p} g_c,   Ḡ = Σ_p G_p / N,

and under the contact bootstrap (M draws among M) Var_contacts = C = Σ_c (g_c - ḡ)²: the A and C
of measure_noise's docstring, centred as a multinomial draw centres them (its total is fixed).
The measures are ratios, unchanged when every weight is scaled, so Σ_c g_c = 0 and the centring
changes nothing for them; for a statistic linear in u it is what makes A - C the bootstrap's
variance (tests/test_measure_noise_delta.py). se = sqrt(max(A - C, 0)), se_contacts = sqrt(C),
as the bootstrap's sqrt(max(Var_p - Var_c, 0)) and sqrt(Var_c).

A region's measures are F(L, D) (contact_sums.region_measures) of its linear sums L = Σ u x_c,
x_c = [1, n⊗n, f_n, f⊗l], and its density sums D = Σ u y_c, y_c = [f_n n⊗n / d_c, f_t⊗n / d_c,
s_c f⊗l] with d_c = max(1 + a^c:n⊗n, DENSITY_FLOOR) and s_c = [f_n > <f_n>]. D depends on u
directly and through a^c(L) and the mean force <f_n> = Σu f_n / Σu (the cut of the strong set):

    g_c = (∂F/∂L + ∂F/∂D ∂D/∂a^c ∂a^c/∂L + ∂F/∂D_strong ∂D_strong/∂<f_n> ∂<f_n>/∂L) · x_c
          + ∂F/∂D · y_c,

    ∂D_χ/∂a^c = -Σ_c y_χ,c ⊗ n⊗n_c / d_c (zero where d_c is the floor),
    ∂D_strong/∂<f_n> = -Σ_c δ(f_n,c - <f_n>) f⊗l_c   (the contacts at the cut leave the strong set
                                                       as the mean rises).

The δ is a Gaussian kernel of Silverman's bandwidth 0.9 min(σ, IQR/1.34) n^(-1/5) of the
region's normal forces: the bootstrap's mean moves by about σ/sqrt(M), a window that holds
~sqrt(M) contacts, and what the delta method needs is the smooth density times E[f⊗l | f_n] at
the mean, which a kernel of Silverman's width (the usual rule for a one-mode density; it spans
~M^(4/5) contacts, far more than that window) estimates with little noise. The term is far from
negligible, and the bandwidth hardly matters (measured
on the network of tests/test_measure_noise_delta.py against a B = 20 000 bootstrap, at 35 000
and 69 000 contacts): without it the strong pressure share's se is 2.3-2.5 times the
bootstrap's and its se_contacts 1.8-1.9 times (the deviator share's 1.14-1.19 and 1.06-1.09),
with it they agree within 3 %; half or twice the bandwidth moves them by under 0.5 %.

∂F/∂(L, D) and ∂a^c/∂L are central differences on the aggregate sums only (a few dozen numbers
per region), each sum stepped by STEP times the largest sum of its tensor: F is a smooth
function of ratios of those sums, so the error falls as STEP². Measured on the test network
(35 000 contacts): the se move by 1.2e-7 relative from STEP = 1e-5 to 1e-4, 1e-8 to 3e-5 and
1.2e-9 to 1e-6, so at 1e-5 they are good to ~1e-9, against the bootstrap's own ~3 % at B = 2000.

What the linearisation leaves out is of relative order 1/sqrt(M): against a B = 20 000 bootstrap
(0.5 % Monte-Carlo error on se_contacts) the largest gap, the strong pressure share's se_contacts,
is 2.6 % at 35 000 contacts and 2.0 % at 69 000; the other measures' are within 1 % at 69 000.

Per-particle measures are ratios of sums T = Σ w a / Σ w b (mean q6, order fractions, Voronoi
packing): their influence is (a_p - T b_p) / Σ b, and their variance Σ_p g_p² (Σ_p g_p = 0).

The passes over the contacts are taken in parts on both cores (parallel.run_chunks) and added in
part order, the regions' influences and errors a region a thread: the same doubles on any number
of threads. Times against the bootstrap: measure_noise.DELTA_FROM_CONTACTS.
"""

from __future__ import annotations

import numpy as np

from contactnet.analysis.anisotropy import DENSITY_FLOOR, contact_anisotropy
from contactnet.analysis.contact_sums import CONTACT_MEASURES, ContactColumns, janssen_of_sums, region_measures
from contactnet.parallel import run_chunks

# relative step of the central differences on the aggregate sums (module docstring: the se
# are good to ~1e-9 with it); about the cube root of the double's epsilon, where truncation
# (~STEP²) and rounding (~eps/STEP) balance
STEP = 1e-5

# contacts per vectorised step of the passes (contiguous, so the columns are views): bounds
# their (PART, 9) temporaries
PART = 200_000


def _gradient(function, point: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """∂function/∂point (K, P) at point (P,) by central differences of step STEP·scale; function
    maps rows of points (B, P) to rows of values (B, K)."""
    p = len(point)
    step = STEP * np.where(scale > 0.0, scale, 1.0)
    rows = np.tile(point, (2 * p, 1))
    diagonal = np.arange(p)
    rows[diagonal, diagonal] += step
    rows[p + diagonal, diagonal] -= step
    values = function(rows)
    return ((values[:p] - values[p:]) / (rows[diagonal, diagonal] - rows[p + diagonal, diagonal])[:, None]).T


def _slices(m: int):
    for first in range(0, m, PART):
        yield slice(first, min(first + PART, m))


def _bandwidth(values: np.ndarray) -> float:
    """Silverman's rule 0.9 min(σ, IQR/1.34) n^(-1/5) (module docstring)."""
    q1, q3 = np.percentile(values, [25.0, 75.0])
    spread = min(np.std(values), (q3 - q1) / 1.34) or np.std(values)
    return 0.9 * spread * len(values) ** -0.2


def _density_terms(contacts: ContactColumns, part: slice, a_c: np.ndarray, mean: np.ndarray):
    """For the contacts of part and each region (a^c (R, 9), mean force (R,)): 1/d (P, R), the
    strong indicator s (P, R), and 1/d where d is above the floor, else 0 (∂d/∂a^c is 0 there)."""
    density = 1.0 + contacts.nn[part] @ a_c.T
    inverse = 1.0 / np.maximum(density, DENSITY_FLOOR)
    strong = (contacts.fn[part][:, None] > mean[None, :]).astype(float)
    return inverse, strong, np.where(density > DENSITY_FLOOR, inverse, 0.0)


def _group_scale(sums: np.ndarray) -> np.ndarray:
    """The step scale of each aggregate sum of a region (47,): the largest magnitude in its group
    (Σu; the 9 of Σu n⊗n; Σu f_n; the 9 of each tensor sum), so that a component that vanishes
    (an off-diagonal) is stepped on the scale of its tensor."""
    groups = [(0, 1), (1, 10), (10, 11), (11, 20), (20, 29), (29, 38), (38, 47)]
    scale = np.empty(len(sums))
    for first, last in groups:
        scale[first:last] = np.abs(sums[first:last]).max()
    return scale


def _in_parts(sums_of_part, m: int, threads: int | None) -> list[np.ndarray]:
    """The sums of sums_of_part(slice) -> [arrays] over the slices of m contacts, on `threads`
    threads, added in slice order (the same doubles on any number of threads)."""
    parts = list(_slices(m))
    done = run_chunks(lambda k: sums_of_part(parts[k]), len(parts), threads)
    return [np.sum([part[k] for part in done], axis=0) for k in range(len(done[0]))]


def _coefficients(contacts: ContactColumns, threshold: bool, threads: int | None = None):
    """Per region: a^c (R, 9), the mean force (R,) and the influence's coefficients on x_c
    (R, 5, 20) and y_c (R, 5, 27) (module docstring), from two passes over the contacts."""
    m, regions = contacts.member.shape

    def linear_sums(part: slice) -> list[np.ndarray]:
        inside = contacts.member[part].astype(float)
        return [np.concatenate([inside.sum(axis=0)[:, None], inside.T @ contacts.nn[part],
                                (inside.T @ contacts.fn[part])[:, None], inside.T @ contacts.terms[part]], axis=1)]
    linear, = _in_parts(linear_sums, m, threads)
    total = linear[:, 0]
    safe = np.where(total > 0.0, total, 1.0)
    a_c = contact_anisotropy(total, linear[:, 1:10]).reshape(regions, 9)
    mean = linear[:, 10] / safe
    h = np.array([_bandwidth(contacts.fn[contacts.member[:, r] > 0]) if total[r] > 0 else 0.0
                  for r in range(regions)])
    width = np.where(h > 0.0, h, 1.0)

    def density_sums(part: slice) -> list[np.ndarray]:
        """D (R, 27), ∂D_χ/∂a^c (R, 18, 9) and ∂D_strong/∂<f_n> (R, 9) of the part's contacts."""
        nn, fn, ftn, terms = contacts.nn[part], contacts.fn[part], contacts.ftn[part], contacts.terms[part]
        inside = contacts.member[part].astype(float)
        inverse, strong, sloped = _density_terms(contacts, part, a_c, mean)
        weight = inside * inverse
        density = np.concatenate([(weight * fn[:, None]).T @ nn, weight.T @ ftn, (inside * strong).T @ terms], axis=1)
        chi_by_a_c = np.empty((regions, 18, 9))
        for r in range(regions):
            # ∂(u y_χ)/∂a^c = -u y_χ ⊗ n⊗n / d
            slope = weight[:, r] * sloped[:, r]
            chi_by_a_c[r, :9] = -(nn.T @ (nn * (slope * fn)[:, None]))
            chi_by_a_c[r, 9:] = -(ftn.T @ (nn * slope[:, None]))
        # equal forces (h = 0) have no density at the cut to estimate
        kernel = inside * np.where(h > 0.0, np.exp(-0.5 * ((fn[:, None] - mean) / width) ** 2)
                                   / (width * np.sqrt(2.0 * np.pi)), 0.0)
        return [density, chi_by_a_c, -(kernel.T @ terms)]
    density, chi_by_a_c, strong_by_mean = _in_parts(density_sums, m, threads)
    of_x, of_y = np.zeros((regions, 5, 20)), np.zeros((regions, 5, 27))
    for r in range(regions):
        if total[r] <= 0.0:
            of_x[r] = of_y[r] = np.nan
            continue
        sums = np.concatenate([linear[r], density[r]])
        by_sums = _gradient(lambda rows: region_measures(rows[:, 0], rows[:, 1:10], rows[:, 11:20], rows[:, 20:29],
                                                         rows[:, 29:38], rows[:, 38:47]),
                            sums, _group_scale(sums))
        a_c_by_linear = _gradient(lambda rows: contact_anisotropy(rows[:, 0], rows[:, 1:10]).reshape(-1, 9),
                                  sums[:10], _group_scale(sums)[:10])
        mean_by_linear = np.zeros(20)
        mean_by_linear[0], mean_by_linear[10] = -mean[r] / total[r], 1.0 / total[r]
        of_x[r] = by_sums[:, :20]
        of_x[r, :, :10] += by_sums[:, 20:38] @ chi_by_a_c[r] @ a_c_by_linear
        if threshold:
            of_x[r] += (by_sums[:, 38:47] @ strong_by_mean[r])[:, None] * mean_by_linear[None, :]
        of_y[r] = by_sums[:, 20:47]
    return a_c, mean, of_x, of_y


def region_influences(contacts: ContactColumns, threshold: bool = True):
    """For each region (column of contacts.member) in turn, the influences g (M, 5) of every
    contact on the region's CONTACT_MEASURES at u = 1 (module docstring; 0 for a contact outside
    it, NaN for a region without contacts). threshold=False leaves out the strong set's move with
    the mean (the derivative at a fixed strong set, which differentiating one contact's weight sees)."""
    coefficients = _coefficients(contacts, threshold)
    for r in range(contacts.member.shape[1]):
        yield _influences(contacts, coefficients, r)


def _influences(contacts: ContactColumns, coefficients, r: int) -> np.ndarray:
    """g (M, 5) of region r from _coefficients' (a^c, mean, of_x, of_y), a pass over the contacts."""
    a_c, mean, of_x, of_y = coefficients
    m = len(contacts.fn)
    g = np.empty((m, len(CONTACT_MEASURES)))
    by_nn = np.concatenate([of_x[r, :, 1:10], of_y[r, :, :9]]).T         # (9, 10)
    by_terms = np.concatenate([of_x[r, :, 11:20], of_y[r, :, 18:]]).T    # (9, 10)
    for part in _slices(m):
        inverse, strong, _sloped = _density_terms(contacts, part, a_c[r:r + 1], mean[r:r + 1])
        fn = contacts.fn[part][:, None]
        nn, terms = contacts.nn[part] @ by_nn, contacts.terms[part] @ by_terms
        g[part] = contacts.member[part, r:r + 1] * (
            of_x[r, :, 0] + nn[:, :5] + fn * of_x[r, :, 10] + terms[:, :5]
            + fn * inverse * nn[:, 5:] + inverse * (contacts.ftn[part] @ of_y[r, :, 9:18].T)
            + strong * terms[:, 5:])
    return g


def layer_influences(contacts: ContactColumns) -> tuple[np.ndarray, np.ndarray]:
    """The contacts in a stress layer and their influences (m,) on their layer's Janssen K at
    u = 1 (each contact is in one layer at most); NaN for a layer without σ_zz."""
    placed = np.flatnonzero(contacts.layer >= 0)
    layer = contacts.layer[placed]
    diagonal = contacts.terms[:, 0::4][placed]                  # σ_xx, σ_yy, σ_zz
    sums = np.stack([np.bincount(layer, diagonal[:, k], contacts.n_layers) for k in range(3)])
    # each sum stepped on the scale of its terms (as the regions' sums: module docstring)
    scale = np.stack([np.bincount(layer, np.abs(diagonal[:, k]), contacts.n_layers) for k in range(3)])
    by_sums = np.array([_gradient(lambda rows: janssen_of_sums(rows.T)[:, None], sums[:, l], scale[:, l])[0]
                        for l in range(contacts.n_layers)]).reshape(-1, 3)
    return placed, np.einsum("ck,ck->c", by_sums[layer], diagonal)


def _errors(by_particle_squares, by_particle_sums, squares, sums, n_particles: int, m: int):
    """se = sqrt(max(A - C, 0)) and se_contacts = sqrt(C) from the particles' Σ_p G_p², Σ_p G_p
    and the contacts' Σ g², Σ g, centred as the multinomial draws are (module docstring)."""
    a = by_particle_squares - by_particle_sums ** 2 / n_particles
    c = squares - sums ** 2 / m
    return np.sqrt(np.maximum(a - c, 0.0)), np.sqrt(np.maximum(c, 0.0))


def dyadic_errors(g: np.ndarray, index_i: np.ndarray, index_j: np.ndarray, n_particles: int,
                  m: int) -> tuple[np.ndarray, np.ndarray]:
    """(se, se_contacts) (K,) of statistics with influences g (m', K) on the contacts between
    index_i and index_j (m',), a subset of the M = m contacts the contact bootstrap draws from."""
    per_particle = np.stack([np.bincount(index_i, column, n_particles) + np.bincount(index_j, column, n_particles)
                             for column in g.T], axis=1)
    return _errors((per_particle ** 2).sum(axis=0), per_particle.sum(axis=0), (g ** 2).sum(axis=0), g.sum(axis=0),
                   n_particles, m)


def _layer_errors(contacts: ContactColumns, index_i: np.ndarray, index_j: np.ndarray,
                  n_particles: int) -> tuple[np.ndarray, np.ndarray]:
    """dyadic_errors of the layers' K, whose influences are one number per contact."""
    from scipy import sparse        # here: a small analysis never comes this way, nor imports scipy
    placed, g = layer_influences(contacts)
    layer, n_layers = contacts.layer[placed], contacts.n_layers
    # a particle's sum per layer: (N, L) sparse, a particle's entries in one layer summed as it
    # is built (coo to csr sums duplicates)
    per_particle = sparse.coo_matrix((np.concatenate([g, g]), (np.concatenate([index_i[placed], index_j[placed]]),
                                                                np.concatenate([layer, layer]))),
                                     shape=(n_particles, n_layers)).tocsr()
    se, se_c = _errors(np.bincount(per_particle.indices, per_particle.data ** 2, n_layers),
                       np.bincount(per_particle.indices, per_particle.data, n_layers),
                       np.bincount(layer, g * g, n_layers), np.bincount(layer, g, n_layers), n_particles,
                       len(contacts.fn))
    empty = np.bincount(layer, minlength=n_layers) == 0          # no K, as the bootstrap's NaN
    se[empty] = se_c[empty] = np.nan
    return se, se_c


def contact_errors(contacts: ContactColumns, index_i: np.ndarray, index_j: np.ndarray, n_particles: int,
                   threads: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The delta method's (se, se_contacts) of every contact measure, in the columns of
    measure_noise's contact statistic: the CONTACT_MEASURES of each region, then each layer's K."""
    index_i, index_j = np.asarray(index_i, np.int64), np.asarray(index_j, np.int64)
    regions = contacts.member.shape[1]
    coefficients = _coefficients(contacts, True, threads)

    def errors(k: int) -> tuple[np.ndarray, np.ndarray]:
        if k == regions:
            return _layer_errors(contacts, index_i, index_j, n_particles)
        return dyadic_errors(_influences(contacts, coefficients, k), index_i, index_j, n_particles, len(contacts.fn))
    # a region (or the layers) a chunk, on both cores: numpy's products and ufuncs release the GIL
    done = run_chunks(errors, regions + 1, threads)
    return np.concatenate([se for se, _ in done]), np.concatenate([se_c for _, se_c in done])


def ratio_errors(numerators: list[np.ndarray], denominators: list[np.ndarray]) -> np.ndarray:
    """The delta method's se of each T = Σ_p a_p / Σ_p b_p under the bootstrap over particles:
    sqrt(Σ_p g_p²) with g_p = (a_p - T b_p) / Σ b (module docstring); NaN where Σ b is 0."""
    out = []
    for a, b in zip(numerators, denominators):
        weight = b.sum()
        if weight == 0.0:
            out.append(np.nan)
            continue
        g = (a - a.sum() / weight * b) / weight
        out.append(np.sqrt(np.sum(g * g) - g.sum() ** 2 / len(g)))
    return np.array(out)
