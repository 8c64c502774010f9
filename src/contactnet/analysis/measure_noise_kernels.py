"""The compiled loops of analysis.measure_noise: the weighted sums over contacts that each bootstrap
resample of the network measures needs (a module of its own, imported at first use: numba's
on-disk cache keeps module-level functions only, and importing numba costs ~0.5 s).

A resample's contact measures are not linear in its weights (a^n and a^t divide by the
resample's own contact density 1 + a^c:nn, the strong network is cut at its own mean force), so
each resample takes two passes over its contacts: the linear sums first, then the sums that
depend on them. One loop per pass, on one core (see analysis.touching on numba's threads),
replaces the (B, M) temporaries numpy would build for each product.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def linear_sums(u, member, nn, fn, terms, layer, total, s_nn, s_fn, s_terms, s_layers):
    """For each row b of contact weights u (B, M) and each region r (member (M, R): the contact
    is in it), over its contacts: Σu, Σu nn (9), Σu f_n and Σu f⊗l (9), into total (R, B),
    s_nn (R, B, 9), s_fn (R, B), s_terms (R, B, 9); and per stress layer (layer (M,), -1: none)
    the diagonal of Σu f⊗l into s_layers (3, B, L). One pass over the contacts serves every
    region (they overlap: the whole bed holds the others), so each contact is read once."""
    regions = member.shape[1]
    total[:] = 0.0
    s_nn[:] = 0.0
    s_fn[:] = 0.0
    s_terms[:] = 0.0
    s_layers[:] = 0.0
    for b in range(u.shape[0]):
        for c in range(u.shape[1]):
            w = u[b, c]
            for r in range(regions):
                if not member[c, r]:
                    continue
                total[r, b] += w
                s_fn[r, b] += w * fn[c]
                for k in range(9):
                    s_nn[r, b, k] += w * nn[c, k]
                    s_terms[r, b, k] += w * terms[c, k]
            l = layer[c]
            if l >= 0:
                for k in range(3):
                    s_layers[k, b, l] += w * terms[c, 4 * k]


@numba.njit(cache=True, nogil=True)
def density_sums(u, member, nn, fn, ftn, terms, a_c, mean, s_chi_n, s_chi_t, s_strong):
    """For each row b of u (B, M) and region r, over its contacts, with
    d_c = max(1 + a_c[r, b]:nn_c, 1e-3) (anisotropy.anisotropy_tensors): Σ u f_n nn / d,
    Σ u (f_t ⊗ n) / d and the Σ u f⊗l of the contacts whose f_n exceeds mean[r, b]
    (networks.strong_shares), into (R, B, 9) arrays."""
    regions = member.shape[1]
    s_chi_n[:] = 0.0
    s_chi_t[:] = 0.0
    s_strong[:] = 0.0
    for b in range(u.shape[0]):
        for c in range(u.shape[1]):
            w = u[b, c]
            for r in range(regions):
                if not member[c, r]:
                    continue
                q = 0.0
                for k in range(9):
                    q += a_c[r, b, k] * nn[c, k]
                d = w / max(1.0 + q, 1e-3)
                g = d * fn[c]
                for k in range(9):
                    s_chi_n[r, b, k] += g * nn[c, k]
                    s_chi_t[r, b, k] += d * ftn[c, k]
                if fn[c] > mean[r, b]:
                    for k in range(9):
                        s_strong[r, b, k] += w * terms[c, k]
