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
def linear_sums(u, sub, nn, fn, terms, total, s_nn, s_fn, s_terms):
    """For each row b of contact weights u (B, M), over the contacts `sub`: Σu, Σu nn (9),
    Σu f_n and Σu f⊗l (9), into total (B,), s_nn (B, 9), s_fn (B,), s_terms (B, 9)."""
    for b in range(u.shape[0]):
        t = 0.0
        f = 0.0
        for k in range(9):
            s_nn[b, k] = 0.0
            s_terms[b, k] = 0.0
        for c in sub:
            w = u[b, c]
            t += w
            f += w * fn[c]
            for k in range(9):
                s_nn[b, k] += w * nn[c, k]
                s_terms[b, k] += w * terms[c, k]
        total[b] = t
        s_fn[b] = f


@numba.njit(cache=True, nogil=True)
def density_sums(u, sub, nn, fn, ftn, terms, a_c, mean, s_chi_n, s_chi_t, s_strong):
    """For each row b of u (B, M), over the contacts `sub`, with d_c = max(1 + a_c[b]:nn_c, 1e-3)
    (anisotropy.anisotropy_tensors): Σ u f_n nn / d, Σ u (f_t ⊗ n) / d and the Σ u f⊗l of the
    contacts whose f_n exceeds mean[b] (networks.strong_shares), into (B, 9) arrays."""
    for b in range(u.shape[0]):
        for k in range(9):
            s_chi_n[b, k] = 0.0
            s_chi_t[b, k] = 0.0
            s_strong[b, k] = 0.0
        cut = mean[b]
        for c in sub:
            w = u[b, c]
            q = 0.0
            for k in range(9):
                q += a_c[b, k] * nn[c, k]
            d = w / max(1.0 + q, 1e-3)
            g = d * fn[c]
            for k in range(9):
                s_chi_n[b, k] += g * nn[c, k]
                s_chi_t[b, k] += d * ftn[c, k]
            if fn[c] > cut:
                for k in range(9):
                    s_strong[b, k] += w * terms[c, k]


@numba.njit(cache=True, nogil=True)
def layer_sums(u, layer, diagonal, out):
    """out[k, b, l] = Σ over the contacts c in layer l (layer[c] >= 0) of u[b, c] diagonal[c, k]."""
    out[:] = 0.0
    for b in range(u.shape[0]):
        for c in range(u.shape[1]):
            l = layer[c]
            if l < 0:
                continue
            w = u[b, c]
            for k in range(3):
                out[k, b, l] += w * diagonal[c, k]
