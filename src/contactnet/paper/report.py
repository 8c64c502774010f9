"""The reproduction's report: the comparison sheet (figure) and report.html (Jinja template).

The HTML refers to its images by paths relative to itself (figures/...), so the folder can be
opened from file:// or moved as a whole. The template lives in report_templates/ next to this
module (package data `report_templates/*.j2`).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import jinja2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from contactnet.atomic import atomic_path  # noqa: E402
from contactnet.analysis.plots import add_footer, log_axes_with_labels  # noqa: E402
from contactnet.analysis.projection import ISOTROPIC_DENSITY, ContactMap  # noqa: E402
from contactnet.analysis.stats import theta_profile  # noqa: E402
from contactnet.case.fingerprint import case_hash  # noqa: E402
from contactnet.paper.results import PAPER_FIGURE  # noqa: E402
from contactnet.paper.sentences import SENTENCES  # noqa: E402

if TYPE_CHECKING:
    from contactnet.paper.results import PaperResult

TEMPLATE_DIR = Path(__file__).with_name("templates")
TEMPLATE = "report.html.j2"
# Colour scale of the comparison sheet: the 99.5th percentile of all six maps' P, so that a few
# very full cells (lattice spots) do not wash out the rest, and all maps share it.
SHARED_SCALE_PERCENTILE = 99.5
FIGURE_MAX_WIDTH = 1100


def pooled_probability(maps: Sequence[ContactMap]) -> tuple[np.ndarray, int]:
    """P of several runs of one case taken together, and their number of contacts: every
    normal of every run counted once, P = Σ counts / Σ total (not the mean of the runs' P)."""
    counts = np.sum([m.counts for m in maps], axis=0)
    total = int(sum(m.total for m in maps))
    return (counts / total if total else np.zeros(maps[0].counts.shape)), total // 2


# the maps' ticks, in degrees like the θ profile below them
PHI_TICKS_DEG = (0, 90, 180, 270, 360)
THETA_TICKS_DEG = (0, 45, 90, 135, 180)


def profile_for_log_axis(probability: np.ndarray, grid) -> np.ndarray:
    """The θ profile per steradian with NaN for rows without a contact: on a log axis a zero
    would be drawn as a vertical drop to the bottom, as if it were a measured dip."""
    density = theta_profile(probability, grid).density
    return np.where(density > 0, density, np.nan)


def comparison_figure(maps: Mapping[str, Sequence[ContactMap]], path: Path, footer: str | None = None) -> Path:
    """The cases' P maps side by side on ONE colour scale, and their θ profiles per steradian.

    Each case's seeds are pooled (pooled_probability): three seeds hold three times the
    contacts of one, so the sheet shows the case rather than one run's noise. Maps in a 2 x 3
    grid (θ downward, as the analysis draws them), then one panel with every case's θ profile
    and the isotropic 1/4π. Angles are in degrees throughout (the maps and the profile share
    the θ axis the paper's bands are quoted in); θ rows without a contact are left out of the
    log-scale profile rather than drawn as drops to the axis. Saved as PNG through a temporary name.
    """
    names = list(maps)
    pooled = {name: pooled_probability(runs) for name, runs in maps.items()}
    binning = {name: runs[0].binning for name, runs in maps.items()}
    vmax = float(np.percentile(np.concatenate([p.ravel() for p, _ in pooled.values()]),
                               SHARED_SCALE_PERCENTILE)) or None
    ncols = 3
    nrows = math.ceil(len(names) / ncols)
    fig = plt.figure(figsize=(15, 3.3 * nrows + 3.6))
    # hspace leaves room for each map's title below the φ label of the map above it, wspace for θ labels;
    # the margins are small: the figure is the sheet, with nothing around it
    gs = fig.add_gridspec(nrows + 1, ncols, height_ratios=[1.0] * nrows + [1.15], hspace=0.55, wspace=0.22,
                          left=0.05, right=0.9, top=0.95, bottom=0.08 if footer else 0.06)
    image = None
    for i, name in enumerate(names):
        ax = fig.add_subplot(gs[i // ncols, i % ncols])
        image = ax.imshow(pooled[name][0], origin="upper", extent=(0, 360, 180, 0),
                          aspect="auto", cmap="viridis", vmin=0.0, vmax=vmax, interpolation="nearest")
        ax.set_xticks(PHI_TICKS_DEG)
        ax.set_yticks(THETA_TICKS_DEG)
        seeds = len(maps[name])
        ax.set_title(f"{name.replace('_', ' ')}\n({pooled[name][1]} contacts"
                     + (f", {seeds} seeds pooled)" if seeds > 1 else ")"), fontsize=10)
        ax.set_xlabel("φ [°]")
        ax.set_ylabel("θ [°]")
    if image is not None:
        fig.colorbar(image, ax=fig.axes, label=f"P (one scale; clipped at the {SHARED_SCALE_PERCENTILE:g}th percentile)",
                     shrink=0.6, location="right", pad=0.02)
    ax = fig.add_subplot(gs[nrows, :])
    for name, (probability, _) in pooled.items():
        ax.plot(np.degrees(binning[name].theta_centres), profile_for_log_axis(probability, binning[name]),
                label=name.replace("_", " "), lw=1.2)
    ax.axhline(ISOTROPIC_DENSITY, color="k", ls="--", lw=0.8, label="isotropic 1/4π")
    for lo, hi in ((30, 35), (145, 150)):
        ax.axvspan(lo, hi, color="grey", alpha=0.15)
    log_axes_with_labels(ax, "y")
    ax.set_xlim(0, 180)
    ax.set_xticks(range(0, 181, 15))
    ax.set_xlabel("θ [°] (grey: the paper's bands 30-35° and 145-150°)")
    ax.set_ylabel("density per steradian")
    ax.legend(ncol=7, fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.01))  # above: inside it hid the dips
    if footer:
        add_footer(fig, footer)
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, format="png", dpi=80)
    plt.close(fig)
    return shrink_png(Path(path), Path(path))


def shrink_png(source: Path, target: Path, max_width: int = FIGURE_MAX_WIDTH) -> Path:
    """Copy a PNG scaled down to max_width pixels and quantised to 256 colours.

    The analysis draws its four panels at 130 dpi (about 1800 px, ~0.5 MB); the report shows
    them at most ~1200 px wide, and the committed results must stay under 2 MB.
    """
    from PIL import Image
    with Image.open(source) as img:
        img = img.convert("RGB")
        if img.width > max_width:
            img = img.resize((max_width, round(img.height * max_width / img.width)), Image.LANCZOS)
        img = img.quantize(colors=256)
        with atomic_path(Path(target)) as tmp:
            img.save(tmp, format="PNG", optimize=True)
    return Path(target)


def _number(value: Any, digits: int = 4) -> str:
    """A summary value for a table cell: numbers to `digits` significant digits."""
    if isinstance(value, bool) or value is None:
        return "—" if value is None else str(value)
    if isinstance(value, (int, np.integer)):
        return str(value)
    if isinstance(value, float):
        return f"{value:.{digits}g}" if math.isfinite(value) else "—"
    if isinstance(value, str):
        try:
            return _number(float(value), digits)
        except ValueError:
            return value
    if isinstance(value, Mapping):
        for key in ("mean", "value", "anisotropy", "deviator_norm"):
            if key in value:
                return _number(value[key], digits)
        return json.dumps(value)[:80]
    if isinstance(value, (list, tuple)):
        return json.dumps(np.round(np.asarray(value, dtype=float), 3).tolist())
    return str(value)


STAT_KEYS = ("n_particles", "n_contacts", "coordination_number", "coordination_number_without_rattlers",
             "packing_fraction_core", "equator_fraction", "fabric_anisotropy", "fabric_eigenvalues",
             "timestep")


def _context(result: "PaperResult", out_dir: Path) -> dict[str, Any]:
    """Everything the template shows, as plain values (paths relative to the report)."""

    def rel(path: Path | None) -> str | None:
        return os.path.relpath(path, out_dir) if path is not None else None

    cases = []
    for r in result.cases:
        c = r.case
        first = next((s for s in r.runs if s.measures is not None), None)
        stats = {k: _number(first.summary.get(k)) for k in STAT_KEYS} if first else {}
        figure = out_dir / "figures" / f"{r.name}.png"
        cases.append({
            "name": r.name, "title": r.name.replace("_", " "), "scale": r.scale,
            "full": r.case.particles.count >= 3000, "paper_figure": PAPER_FIGURE.get(r.name, ""),
            "description": c.description, "particles": c.particles.count, "diameter_mm": c.particles.diameter * 1e3,
            "container": c.container.shape, "width_d": c.container.width_in_diameters,
            "height_d": c.container.height_in_diameters, "filling": c.filling.method,
            "modulus": c.contact.effective_modulus, "E_MPa": c.particles.material.youngs_modulus / 1e6,
            "nu": c.particles.material.poisson_ratio, "friction": c.particles.friction,
            "rayleigh_fraction": c.numerics.timestep_rayleigh_fraction,
            "runs": [{"k": s.seed_index, "seed": s.seed, "status": s.status, "reused": s.reused,
                      "wall_time": _number(s.wall_time, 4), "error": s.error, "redone": s.redone_because,
                      "provenance": s.provenance.line() if s.provenance else None,
                      "processes": s.processes,
                      "contacts": s.measures.n_contacts if s.measures else None} for s in r.runs],
            "stats": stats,
            "figure": rel(figure) if figure.is_file() else None,
        })
    table = result.table
    variant = None
    if result.variant is not None:
        v = result.variant
        variant = {"name": v.name, "runs": [{"k": s.seed_index, "seed": s.seed, "status": s.status,
                                             "wall_time": _number(s.wall_time, 4), "error": s.error,
                                             "processes": s.processes}
                                            for s in v.runs]}
    o = result.options
    command = (f"contactnet paper -o {o.out_dir} --cases {o.cases_dir} --seeds {o.seeds} --np {o.np} "
               f"--jobs {o.jobs} --engine {o.engine} --modulus-case {o.modulus_case or 'none'} "
               f"--modulus-seeds {o.modulus_seeds}" + (" --rerun" if o.rerun else "") +
               (" --no-rerun" if o.no_rerun else "") + (" --force" if o.force else "") +
               (f" --only {','.join(o.only)}" if o.only else ""))
    siblings = []
    for other in sorted(out_dir.glob("*/report.html")):
        siblings.append(rel(other))
    from contactnet import __version__
    groups = list(result.cases) + ([result.variant] if result.variant is not None else [])
    return {
        "engine": result.engine, "minidem": result.engine == "minidem",
        "engines_of_runs": sorted({s.provenance.engine_text for g in groups for s in g.runs if s.provenance}),
        "contactnet_version": __version__,
        "case_hashes": [(g.name, case_hash(g.case)) for g in groups],
        "generated": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "command": command, "wall_time": result.wall_time, "machine": result.machine,
        "run_time": run_wall_time(result),
        "cases": cases, "case_names": table.cases, "claims": table.claims,
        "decision_rule": table.decision_rule, "variant": variant,
        "sentences": [sentence.to_json() for sentence in SENTENCES],
        "comparison": rel(result.comparison_figure), "not_run": result.not_run, "notes": list(o.notes),
        "seeds": o.seeds, "siblings": siblings, "stat_keys": STAT_KEYS,
        "parent": "../report.html" if (out_dir.parent / "report.html").is_file() else None,
        "all_full": all(c["full"] for c in cases), "any_full": any(c["full"] for c in cases),
    }


def run_wall_time(result: "PaperResult") -> float:
    """Sum of the engine wall times recorded by every run (variant included), reused or not."""
    groups = list(result.cases) + ([result.variant] if result.variant is not None else [])
    return float(sum(s.wall_time or 0.0 for g in groups for s in g.runs))


def render_report(context: Mapping[str, Any]) -> str:
    """report.html's text from the Jinja template and a context built by _context."""
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(TEMPLATE_DIR),
                             autoescape=jinja2.select_autoescape(["html", "j2"]),
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    return env.get_template(TEMPLATE).render(**context)


def write_report(result: "PaperResult", path: Path) -> Path:
    """Render report.html next to its figures (through a temporary name)."""
    path = Path(path)
    html = render_report(_context(result, path.parent))
    with atomic_path(path) as tmp:
        tmp.write_text(html, encoding="utf-8")
    return path
