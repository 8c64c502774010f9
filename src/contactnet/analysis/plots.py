"""Figures of one analysed frame (matplotlib, Agg backend), saved as PNG and PDF.

Figure 1 ("network"), the paper's four panels (Figs 4-8):
  (a) P on the (φ, θ) plane; (b) a 3D view of the deposit, spheres as scatter sized by radius
  and coloured by height; (c) P as 3D bars, aggregated to BAR_CELL_DEG cells (a 2° grid has
  16,200 bars, which hide one another; the bar height is the P summed over the coarse cell);
  (d) the normalised force map.
Figure 2 ("density"): the density per steradian on (φ, θ); equal-area (Lambert azimuthal)
  views of the upper (θ < π/2) and lower (θ > π/2) hemispheres, as in Fisher et al. (1987);
  the θ profile per steradian with its bootstrap band and the isotropic 1/4π line.
Dense artists (the polar meshes, bars and spheres) are rasterised inside the PDFs.
Layout of the (φ, θ) maps: φ along x from 0 to 2π, θ along y increasing DOWNWARD (the north
pole θ = 0 at the top, like a map of the globe), axes in radians with π ticks.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.layout_engine import ConstrainedLayoutEngine  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402

from contactnet.atomic import atomic_path  # noqa: E402
from contactnet.analysis.export import FIGURE_FORMATS  # noqa: E402
from contactnet.analysis.projection import ISOTROPIC_DENSITY, ContactMap  # noqa: E402

BAR_CELL_DEG = 10.0
COLOUR_PERCENTILE = 99.0
PHI_TICKS = ([0, math.pi / 2, math.pi, 3 * math.pi / 2, 2 * math.pi], ["0", "π/2", "π", "3π/2", "2π"])
THETA_TICKS = ([0, math.pi / 4, math.pi / 2, 3 * math.pi / 4, math.pi], ["0", "π/4", "π/2", "3π/4", "π"])


def log_axes_with_labels(ax, which: str = "xy") -> None:
    """Log axes (`which`: "x", "y" or "xy") whose ticks carry numbers even over less than a decade: majors at 1, 2
    and 5 times the powers of ten, or at every 1..9 times them where the data spans less than
    about a decade (else an axis may show one label or none), written plainly (3, 10, 0.02)."""
    from matplotlib.ticker import LogLocator, NullFormatter, StrMethodFormatter

    axes = [(ax.xaxis, ax.set_xscale, ax.get_xlim)] if "x" in which else []
    axes += [(ax.yaxis, ax.set_yscale, ax.get_ylim)] if "y" in which else []
    for _, set_scale, _ in axes:
        set_scale("log")
    for axis, _, limits in axes:
        lo, hi = limits()
        decades = math.log10(hi / lo) if lo > 0 and hi > lo else 0.0
        subs = (1.0, 2.0, 5.0) if decades > 1.2 else tuple(float(k) for k in range(1, 10))
        axis.set_major_locator(LogLocator(base=10, subs=subs, numticks=30))
        axis.set_major_formatter(StrMethodFormatter("{x:g}"))
        axis.set_minor_formatter(NullFormatter())
    ax.tick_params(labelsize=8)


def _phi_theta_axes(ax, title: str) -> None:
    ax.set_xticks(*PHI_TICKS)
    ax.set_yticks(*THETA_TICKS)
    ax.set_xlabel("φ [rad]")
    ax.set_ylabel("θ [rad] (0 = up)")
    ax.set_title(title, fontsize=10)


def colour_limit(values: np.ndarray, percentile: float = COLOUR_PERCENTILE) -> float:
    """Top of the colour scale: a high percentile of the non-empty cells, so that a few hot
    cells (the tiny polar cells of a density map above all) do not leave the rest black."""
    filled = values[values > 0]
    if filled.size == 0:
        return 1.0
    return float(np.percentile(filled, percentile)) or float(filled.max())


def _map_panel(fig, ax, values: np.ndarray, title: str, label: str, cmap: str = "viridis") -> None:
    """A (θ, φ) map drawn with θ increasing downward; cells above the colour limit saturate."""
    vmax = colour_limit(values)
    image = ax.imshow(values, origin="upper", extent=(0, 2 * math.pi, math.pi, 0), aspect="auto",
                      cmap=cmap, interpolation="nearest", vmin=0.0, vmax=vmax)
    _phi_theta_axes(ax, title)
    fig.colorbar(image, ax=ax, label=label, shrink=0.85, extend="max" if values.max() > vmax else "neither")


def _coarsen(values: np.ndarray, factor: int) -> np.ndarray:
    t, p = values.shape
    return values.reshape(t // factor, factor, p // factor, factor).sum(axis=(1, 3))


def _bars_panel(ax, cmap: ContactMap) -> None:
    grid = cmap.binning
    factor = max(1, int(round(BAR_CELL_DEG / grid.bins_deg)))
    if grid.n_theta % factor:
        factor = 1
    coarse = _coarsen(cmap.probability, factor)
    step = math.radians(grid.bins_deg * factor)
    t_idx, p_idx = np.meshgrid(np.arange(coarse.shape[0]), np.arange(coarse.shape[1]), indexing="ij")
    x = p_idx.ravel() * step
    y = t_idx.ravel() * step
    h = coarse.ravel()
    colours = plt.cm.viridis(h / h.max() if h.max() > 0 else h)
    # heights in units of 10^e, so that the z ticks are short numbers (0, 1, 2, 3), not 0.0035
    exponent = math.floor(math.log10(h.max())) if h.max() > 0 else 0
    h = h / 10.0 ** exponent
    bars = ax.bar3d(x, y, np.zeros_like(h), 0.9 * step, 0.9 * step, h, color=colours, shade=True, linewidth=0)
    bars.set_rasterized(True)     # thousands of polygons: a PDF stays small and quick to write
    ax.set_xticks(*PHI_TICKS)
    ax.set_yticks(*THETA_TICKS)
    ax.set_xlabel("φ [rad]")
    ax.set_ylabel("θ [rad]")
    unit = f" [×$10^{{{exponent}}}$]" if exponent else ""
    ax.set_zlabel(f"P per {grid.bins_deg * factor:g}° cell{unit}")
    ax.zaxis.set_major_locator(MaxNLocator(4))
    _space_3d_labels(ax)
    ax.set_title(f"(c) P as bars ({grid.bins_deg * factor:g}°×{grid.bins_deg * factor:g}° cells)", fontsize=10)
    ax.view_init(elev=35, azim=-60)


# Distances (points) between a 3-D axis, its tick labels and its label: matplotlib's defaults
# let the label sit on long tick labels (the z axis above all)
TICK_PAD_3D = 1.0
LABEL_PAD_3D = 10.0


def _space_3d_labels(ax) -> None:
    """Keep the axis labels of a 3-D panel clear of its tick labels."""
    ax.tick_params(axis="both", pad=TICK_PAD_3D, labelsize=8)
    ax.tick_params(axis="z", pad=TICK_PAD_3D + 2.0, labelsize=8)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.labelpad = LABEL_PAD_3D


def _deposit_panel(fig, ax, positions: np.ndarray, radii: np.ndarray) -> None:
    if positions.shape[0] == 0:
        # an empty frame is a valid result: say so where the deposit would be
        ax.set_title("(b) deposit: no particles in this frame", fontsize=10)
        return
    # Marker area in points² from the radius relative to the bed's width: a rough true size.
    span = float(np.ptp(positions[:, 0])) or 1.0
    size = (radii / span * 150.0) ** 2 * math.pi
    # millimetres: a grain-sized scene reads as 10, 20 rather than 0.010, 0.020
    positions = positions * 1e3
    points = ax.scatter(positions[:, 0], positions[:, 1], positions[:, 2], s=size, c=positions[:, 2],
                        cmap="plasma", depthshade=True, linewidths=0, rasterized=True)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(4))
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    _space_3d_labels(ax)
    ax.set_title("(b) deposit, coloured by height", fontsize=10)
    try:
        ax.set_box_aspect(np.ptp(positions, axis=0) + 1e-12)
    except AttributeError:
        pass
    fig.colorbar(points, ax=ax, label="height z [mm]", shrink=0.6, pad=0.12)


FOOTER_FONT_SIZE = 7


def add_footer(fig, text: str) -> None:
    """A provenance line along the bottom edge of a figure (engine, case and hash, version),
    so that a figure separated from its folder still says what made it."""
    fig.text(0.005, 0.003, text, fontsize=FOOTER_FONT_SIZE, color="0.35", ha="left", va="bottom")


# zlib level of the PNGs: the same pixels as the default 6, ~0.1-0.3 s less per figure (the
# 14x10 in network figure at 130 dpi: 0.67-0.79 s against 0.82-1.0 s a save, loaded machine),
# files ~16 % larger (505 against 435 kB)
PNG_COMPRESSION = 1


def savefig_options(ext: str) -> dict:
    """The savefig keywords of a format beyond dpi (the PNG's compression level)."""
    return {"pil_kwargs": {"compress_level": PNG_COMPRESSION}} if ext == "png" else {}


def _drop_done_layout(fig) -> None:
    """Take away the placeholder layout engine `fig.tight_layout()` leaves behind. savefig draws
    the whole figure once more, text and all, before it renders, whenever the figure has a
    layout engine, even one that lays nothing out. Without it the files are byte for byte
    the same (PNG and PDF compared) and a save takes ~35 % less (the network figure: 0.30 ->
    0.20 s a PNG, 0.31 -> 0.18 s a PDF)."""
    if not isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine):
        fig.set_layout_engine(None)


def save_figure(fig, stem: Path, dpi: int = 130) -> list[Path]:
    """Save as stem.png and stem.pdf (FIGURE_FORMATS), each through a temporary name. A
    constrained layout is solved by the first save and kept for the others."""
    out = []
    _drop_done_layout(fig)
    for ext in FIGURE_FORMATS:
        path = Path(f"{stem}.{ext}")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=ext, dpi=dpi, **savefig_options(ext))
        out.append(path)
        fig.set_layout_engine(None)     # laid out now: the next format keeps this layout
    plt.close(fig)
    return out


def network_figure(cmap: ContactMap, positions: np.ndarray, radii: np.ndarray, title: str, stem: Path,
                   footer: str | None = None) -> list[Path]:
    """The paper's four panels (a)-(d) for one frame, with an optional provenance footer line;
    returns the PNG and PDF paths."""
    return save_figure(network_panels(cmap, positions, radii, title, footer), stem)


def network_panels(cmap: ContactMap, positions: np.ndarray, radii: np.ndarray, title: str,
                   footer: str | None = None):
    """The matplotlib Figure of network_figure, not saved (a notebook shows it)."""
    fig = plt.figure(figsize=(14, 10))
    fig.suptitle(title, fontsize=12)
    _map_panel(fig, fig.add_subplot(2, 2, 1), cmap.probability,
               f"(a) P(φ, θ), {cmap.binning.bins_deg:g}° cells", "P = count / total")
    _deposit_panel(fig, fig.add_subplot(2, 2, 2, projection="3d"), positions, radii)
    _bars_panel(fig.add_subplot(2, 2, 3, projection="3d"), cmap)
    _map_panel(fig, fig.add_subplot(2, 2, 4), cmap.force_map, "(d) mean normal force, normalised",
               "force / largest cell mean", cmap="inferno")
    fig.tight_layout(rect=(0, 0.02 if footer else 0.0, 1, 1))   # room for the footer line
    if footer:
        add_footer(fig, footer)
    return fig


def _hemisphere_panel(fig, ax, cmap: ContactMap, upper: bool, vmax: float) -> None:
    """Lambert azimuthal equal-area view: radius 2 sin(θ'/2), θ' from the pole of the hemisphere."""
    grid = cmap.binning
    half = grid.n_theta // 2
    rows = slice(0, half) if upper else slice(half, grid.n_theta)
    edges = grid.theta_edges[: half + 1] if upper else (math.pi - grid.theta_edges[half:])[::-1]
    values = cmap.density[rows] if upper else cmap.density[rows][::-1]
    radius = 2.0 * np.sin(edges / 2.0)
    mesh = ax.pcolormesh(grid.phi_edges, radius, values, shading="flat", cmap="viridis", vmin=0, vmax=vmax,
                         rasterized=True)
    ax.set_yticks(2.0 * np.sin(np.radians([30, 60, 90]) / 2.0), ["π/6", "π/3", "π/2"], fontsize=7, color="white")
    ax.set_rlabel_position(67.5)
    ax.set_xticks(PHI_TICKS[0][:-1], ["φ = 0", "π/2", "π", "3π/2"], fontsize=8)
    ax.set_title(("upper hemisphere θ < π/2 (centre θ = 0)" if upper
                  else "lower hemisphere θ > π/2 (centre θ = π)")
                 + "\nLambert equal-area, rings: angle from the centre", fontsize=9)
    fig.colorbar(mesh, ax=ax, label="density [1/sr]", shrink=0.7, pad=0.1,
                 extend="max" if values.max() > vmax else "neither")


def density_figure(cmap: ContactMap, profile_density: np.ndarray, profile_std: np.ndarray,
                   title: str, stem: Path, footer: str | None = None) -> list[Path]:
    """Density per steradian map, Lambert equal-area hemispheres and the θ profile with noise,
    with an optional provenance footer line."""
    fig = plt.figure(figsize=(14, 9))
    fig.suptitle(title, fontsize=12)
    _map_panel(fig, fig.add_subplot(2, 2, 1), cmap.density, "density per steradian P/ΔΩ",
               "density [1/sr] (isotropic 1/4π ≈ 0.080)")
    vmax = colour_limit(cmap.density)
    _hemisphere_panel(fig, fig.add_subplot(2, 2, 2, projection="polar"), cmap, True, vmax)
    _hemisphere_panel(fig, fig.add_subplot(2, 2, 4, projection="polar"), cmap, False, vmax)
    ax = fig.add_subplot(2, 2, 3)
    centres = cmap.binning.theta_centres
    ax.fill_between(centres, profile_density - profile_std, profile_density + profile_std,
                    color="tab:blue", alpha=0.3, label="bootstrap ±1 std")
    ax.plot(centres, profile_density, color="tab:blue", lw=1.2, label="θ profile")
    ax.axhline(ISOTROPIC_DENSITY, color="k", ls="--", lw=1, label="isotropic 1/4π")
    ax.set_xticks(*THETA_TICKS)
    ax.set_xlim(0, math.pi)
    ax.set_xlabel("θ [rad]")
    ax.set_ylabel("density per steradian [1/sr]")
    ax.set_title(f"θ profile ({cmap.binning.bins_deg:g}° rows)", fontsize=10)
    ax.legend(fontsize=8)
    fig.tight_layout(rect=(0, 0.02 if footer else 0.0, 1, 1))   # room for the footer line
    if footer:
        add_footer(fig, footer)
    return save_figure(fig, stem)
