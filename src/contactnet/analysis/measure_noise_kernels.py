"""The compiled loops of analysis.measure_noise: the weighted sums over contacts that each bootstrap
resample of the network measures needs (a module of its own, imported at first use: numba's
on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s).

A resample's contact measures are not linear in its weights (a^n and a^t divide by the
resample's own contact density 1 + a^c:nn, the strong network is cut at its own mean force), so
each resample takes two passes over its contacts: the linear sums first, then the sums that
depend on them. One loop per pass, on one core (see analysis.touching on numba's threads),
replaces the (B, M) temporaries numpy would build for each product.

Each pass serves a block of resamples at once: the weights come as columns (one row per contact
or particle, one column per resample), the sums as (..., block) arrays, so a contact's numbers
are read once per block and the innermost loop runs over the block's resamples, which the
compiler turns into SIMD lanes. Every sum still adds its terms in contact order with the
operations of the one-resample loop, so the sums are the same doubles. Measured
(a synthetic network of 900 000 contacts in 3 regions, thread CPU, min of 3): 75 ms a
resample for the one-resample loops with their (B, M) weight array, 43 ms in blocks of 8, 24 ms
in blocks of 32, 19 ms in blocks of 64.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def _block_weights(columns, index_i, index_j, by_particle, c, u):
    """Contact c's weight in each resample of the block into u: by particle, the weights of its
    two particles' rows less one (measure_noise's dyadic weights u = w_i + w_j - 1), else row c."""
    if by_particle:
        a = index_i[c]
        e = index_j[c]
        for t in range(u.shape[0]):
            u[t] = (float(columns[a, t]) + float(columns[e, t])) - 1.0
    else:
        for t in range(u.shape[0]):
            u[t] = float(columns[c, t])


@numba.njit(cache=True, nogil=True)
def linear_sums(columns, index_i, index_j, by_particle, member, nn, fn, terms, layer, first, last,
                total, s_nn, s_fn, s_terms, s_layers):
    """For each resample t of the block (columns: (M, T) contact weights, or with by_particle
    (N, T) particle weights and the contacts' particles index_i, index_j) and each region r
    (member (M, R): the contact is in it), over its contacts: Σu, Σu nn (9), Σu f_n and Σu f⊗l
    (9), into total (R, T), s_nn (R, 9, T), s_fn (R, T), s_terms (R, 9, T); and per stress layer
    (layer (M,), -1: none) the diagonal of Σu f⊗l into s_layers (3, L, T). One pass over the
    contacts serves every region (they overlap: the whole bed holds the others). Contacts first
    to last - 1 are added to the sums as they stand (the caller zeroes them: a pass can be
    taken in parts, in contact order, with the same result)."""
    regions = member.shape[1]
    block = columns.shape[1]
    u = np.empty(block)
    for c in range(first, last):
        _block_weights(columns, index_i, index_j, by_particle, c, u)
        f = fn[c]
        for r in range(regions):
            if not member[c, r]:
                continue
            for t in range(block):
                total[r, t] += u[t]
                s_fn[r, t] += u[t] * f
            for k in range(9):
                x = nn[c, k]
                y = terms[c, k]
                for t in range(block):
                    s_nn[r, k, t] += u[t] * x
                    s_terms[r, k, t] += u[t] * y
        l = layer[c]
        if l >= 0:
            for k in range(3):
                y = terms[c, 4 * k]
                for t in range(block):
                    s_layers[k, l, t] += u[t] * y


@numba.njit(cache=True, nogil=True)
def density_sums(columns, index_i, index_j, by_particle, member, nn, fn, ftn, terms, a_c, mean, first, last,
                 s_chi_n, s_chi_t, s_strong):
    """For each resample t of the block (weights as in linear_sums) and region r, over its
    contacts, with d_c = max(1 + a_c[r, :, t]:nn_c, 1e-3) (anisotropy.anisotropy_tensors):
    Σ u f_n nn / d, Σ u (f_t ⊗ n) / d and the Σ u f⊗l of the contacts whose f_n exceeds
    mean[r, t] (networks.strong_shares), into (R, 9, T) arrays; a_c is (R, 9, T). Contacts
    first to last - 1, added to the sums as they stand (as in linear_sums)."""
    regions = member.shape[1]
    block = columns.shape[1]
    u = np.empty(block)
    q = np.empty(block)
    d = np.empty(block)
    for c in range(first, last):
        _block_weights(columns, index_i, index_j, by_particle, c, u)
        f = fn[c]
        for r in range(regions):
            if not member[c, r]:
                continue
            for t in range(block):
                q[t] = 0.0
            for k in range(9):
                x = nn[c, k]
                for t in range(block):
                    q[t] += a_c[r, k, t] * x
            for t in range(block):
                d[t] = u[t] / max(1.0 + q[t], 1e-3)
            for k in range(9):
                x = nn[c, k]
                y = ftn[c, k]
                for t in range(block):
                    s_chi_n[r, k, t] += (d[t] * f) * x
                    s_chi_t[r, k, t] += d[t] * y
            for k in range(9):
                y = terms[c, k]
                for t in range(block):
                    # adding 0.0 leaves a sum that starts at +0.0 unchanged: the select vectorises
                    s_strong[r, k, t] += u[t] * y if f > mean[r, t] else 0.0
