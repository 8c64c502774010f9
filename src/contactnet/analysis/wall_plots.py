"""The wall figure: wall-normal and shear stress against depth (each band, each sector, the Janssen
fit and its saturation depth) beside the (φ, θ) map of the wall-contact normals."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from contactnet.analysis.plots import add_footer, save_figure  # noqa: E402
from contactnet.analysis.walls import WallAnalysis  # noqa: E402


def wall_figure(walls: WallAnalysis, title: str, stem: Path, footer: str | None = None) -> list[Path]:
    """Write stem.png and stem.pdf; returns their paths."""
    loads = walls.loads
    fig, (ax, mp) = plt.subplots(1, 2, figsize=(10.5, 4.2), gridspec_kw={"width_ratios": [1, 1.4]})
    depth = loads.depth * 1e3
    for s in range(loads.sectors):
        ax.plot(loads.normal_stress[:, s], depth, ".", color="C0", alpha=0.35, ms=4,
                label="σ_n per sector" if s == 0 else None)
    ax.plot(loads.band_normal_stress, depth, "o-", color="C0", label="σ_n (wall normal)")
    ax.plot(loads.band_shear_stress, depth, "s-", color="C1", label="τ (wall shear, downward)")
    fit = loads.janssen
    if fit is not None:
        z = np.linspace(0.0, float(np.nanmax(loads.depth)), 100)
        ax.plot(fit.saturation_stress * (1.0 - np.exp(-z / fit.decay_length)), z * 1e3, "k--",
                label=f"Janssen: K = {fit.K:.2f}, μ_w = {fit.mu_w:.2f}")
        ax.axhline(fit.saturation_depth * 1e3, color="0.5", lw=0.8, ls=":")
        ax.text(ax.get_xlim()[1] * 0.98 if ax.get_xlim()[1] > 0 else 0, fit.saturation_depth * 1e3,
                "95 % saturation", ha="right", va="bottom", fontsize=7, color="0.4")
    ax.invert_yaxis()
    ax.set_xlabel("stress on the side wall [Pa]")
    ax.set_ylabel("depth below the bed surface [mm]")
    ax.set_title(f"floor {loads.floor_load:.3g} N + walls {loads.wall_load:.3g} N = weight "
                 f"{loads.weight:.3g} N ({100 * loads.balance:+.2f} %)", fontsize=8)
    ax.legend(fontsize=7, loc="lower right")
    theta_edges, phi_edges = walls.map_edges
    im = mp.pcolormesh(np.degrees(phi_edges), np.degrees(theta_edges), walls.map_counts, cmap="viridis",
                       shading="flat")
    mp.invert_yaxis()
    mp.set_xlabel("φ [deg]")
    mp.set_ylabel("θ [deg]")
    mp.set_title(f"wall-contact normals (particle → wall), {walls.contacts.n} contacts", fontsize=8)
    fig.colorbar(im, ax=mp, label="contacts per cell")
    fig.suptitle(title, fontsize=9)
    if footer:
        add_footer(fig, footer)
    fig.tight_layout(rect=(0, 0.02, 1, 0.95))
    return save_figure(fig, stem)
