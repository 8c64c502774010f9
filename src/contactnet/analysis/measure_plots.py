"""The figure of the network measures ("measures"), one picture where a table says less:
  (a) the distribution of normal forces f/<f> on a log axis, strong and weak networks shaded,
      with the fitted exponential tail;
  (b) σ_zz, (σ_xx + σ_yy)/2 and Janssen's K over the height of the bed;
  (c) the rotational power spectrum S_l of the contact normals against its isotropic noise;
  (d) q6 against q4 per particle, with the FCC and HCP reference points;
  (e) the distribution of Voronoi local packing fractions, bulk and wall layer apart;
  (f) the Voronoi packing fraction over the height.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from contactnet.analysis.measures import NetworkMeasures  # noqa: E402
from contactnet.analysis.plots import save_figure  # noqa: E402
from contactnet.analysis.order import CRYSTAL_Q6, LATTICE_Q4_Q6  # noqa: E402


MIN_CONTACTS_FOR_K = 20


def _force_panel(ax, normal_force: np.ndarray, measures: NetworkMeasures) -> None:
    nets = measures.regions["whole"].networks
    f = np.asarray(normal_force, dtype=float)
    f = f[np.isfinite(f) & (f > 0)]
    ax.set_xlabel("f / <f>")
    ax.set_ylabel("probability density")
    ax.set_title("(a) normal forces", fontsize=10)
    if f.size == 0 or not np.isfinite(nets.mean_force) or nets.mean_force <= 0:
        ax.text(0.5, 0.5, "no forces", ha="center", va="center", transform=ax.transAxes)
        return
    x = f / nets.mean_force
    edges = np.linspace(0.0, max(float(x.max()), 1.5), 40)
    density, _ = np.histogram(x, bins=edges, density=True)
    centres = 0.5 * (edges[1:] + edges[:-1])
    shown = density > 0
    ax.semilogy(centres[shown], density[shown], "o", ms=3, color="k", label="contacts")
    ax.axvspan(0, 1, color="tab:blue", alpha=0.08, label="weak network")
    ax.axvspan(1, edges[-1], color="tab:red", alpha=0.08, label="strong network")
    if np.isfinite(nets.tail_rate):
        tail = centres[centres > 1]
        share = nets.tail_count / x.size
        ax.semilogy(tail, share * nets.tail_rate * np.exp(-nets.tail_rate * (tail - 1)), "-", color="tab:red",
                    label=f"exp(-{nets.tail_rate:.2f} f/<f>)")
    ax.legend(fontsize=7)


def _stress_panel(ax, measures: NetworkMeasures) -> None:
    layers = [layer for layer in measures.stress_layers if layer.n_contacts]
    ax.set_xlabel("stress [Pa]")
    ax.set_ylabel("height z [m]")
    ax.set_title("(b) stress over the height", fontsize=10, pad=26)
    if not layers:
        ax.text(0.5, 0.5, "no contacts", ha="center", va="center", transform=ax.transAxes)
        return
    z = [0.5 * (layer.z_lo + layer.z_hi) for layer in layers]
    ax.plot([layer.stress[2, 2] for layer in layers], z, "o-", label="σ_zz")
    ax.plot([0.5 * (layer.stress[0, 0] + layer.stress[1, 1]) for layer in layers], z, "s-", label="(σ_xx + σ_yy)/2")
    ax.legend(fontsize=7, loc="upper right")
    # K of a layer with a few contacts or no vertical load is noise: shown only where it means something
    loaded = [(layer.janssen_ratio, zz) for layer, zz in zip(layers, z)
              if layer.n_contacts >= MIN_CONTACTS_FOR_K and layer.stress[2, 2] > 0]
    if loaded:
        k_axis = ax.twiny()
        k_axis.plot([k for k, _ in loaded], [zz for _, zz in loaded], "^:", color="tab:green")
        k_axis.set_xlabel(f"Janssen K (green; layers of ≥ {MIN_CONTACTS_FOR_K} contacts)", color="tab:green",
                          fontsize=8)


def _spectrum_panel(ax, measures: NetworkMeasures) -> None:
    s = measures.spectrum
    # S_0 = 1 always and odd degrees vanish by symmetry: the even degrees from 2 carry the information
    even = (s.degrees % 2 == 0) & (s.degrees >= 2)
    ax.bar(s.degrees[even], s.power[even], color="tab:purple")
    if np.isfinite(s.noise):
        ax.axhline(s.noise, color="k", ls="--", lw=0.8, label="isotropic noise 1/√N_c")
        ax.legend(fontsize=7)
    ax.set_xlabel("degree l")
    ax.set_ylabel("S_l")
    ax.set_xticks(s.degrees[even])
    ax.set_title("(c) power spectrum of the normals", fontsize=10)


def _order_panel(ax, measures: NetworkMeasures) -> None:
    o = measures.order
    good = np.isfinite(o.q4) & np.isfinite(o.q6)
    ax.scatter(o.q4[good], o.q6[good], s=3, alpha=0.4, color="tab:gray", rasterized=True)
    for name, (q4, q6) in LATTICE_Q4_Q6.items():
        ax.plot(q4, q6, "*", ms=12, label=name.upper())
    ax.axhline(CRYSTAL_Q6, color="k", ls=":", lw=0.8)
    fr = o.fractions
    ax.set_title(f"(d) bond order ({o.neighbour_rule}): FCC {fr['fcc']:.0%}, HCP {fr['hcp']:.0%}", fontsize=10)
    ax.set_xlabel("q4")
    ax.set_ylabel("q6")
    ax.legend(fontsize=7)


def _voronoi_panels(ax_hist, ax_profile, measures: NetworkMeasures) -> None:
    ax_hist.set_title("(e) Voronoi local packing fraction", fontsize=10)
    ax_hist.set_xlabel("local packing fraction")
    ax_hist.set_ylabel("particles")
    ax_profile.set_title("(f) Voronoi packing fraction over the height", fontsize=10)
    ax_profile.set_xlabel("packing fraction")
    ax_profile.set_ylabel("height z [m]")
    v = measures.voronoi
    if v is None:
        for ax in (ax_hist, ax_profile):
            ax.text(0.5, 0.5, "no Voronoi cells", ha="center", va="center", transform=ax.transAxes)
        return
    for name, colour in (("bulk", "tab:blue"), ("wall_layer", "tab:orange")):
        fraction = v.regions[name]["packing_fraction"]
        label = name.replace("_", " ") + (f" ({fraction:.3f})" if fraction is not None and np.isfinite(fraction)
                                           else "")
        ax_hist.stairs(v.histogram[name], v.histogram_edges, color=colour, label=label)
    ax_hist.legend(fontsize=7)
    z = 0.5 * (v.z_edges[1:] + v.z_edges[:-1])
    ax_profile.plot(v.profile, z, "o-", ms=3)


def measures_figure(measures: NetworkMeasures, normal_force: np.ndarray, out_dir: Path,
                    footer: str = "", stem: str = "measures") -> list[Path]:
    """Draw the measures figure into out_dir as PNG and PDF; returns the paths written."""
    fig, axes = plt.subplots(2, 3, figsize=(16, 8.5), constrained_layout=True)
    _force_panel(axes[0, 0], normal_force, measures)
    _stress_panel(axes[0, 1], measures)
    _spectrum_panel(axes[1, 0], measures)
    _order_panel(axes[1, 1], measures)
    _voronoi_panels(axes[0, 2], axes[1, 2], measures)
    if footer:
        fig.get_layout_engine().set(rect=(0, 0.025, 1, 0.975))
        fig.text(0.01, 0.004, footer, fontsize=6, color="0.4", ha="left", va="bottom")
    return save_figure(fig, Path(out_dir) / stem, dpi=110)
