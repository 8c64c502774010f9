"""A study's results turned into its outputs: study.csv (one row per point), study.md (one
row per setting with the free/changes verdict) and the Pareto figure (error against time).

Rule (study_metrics.judge): a setting is "free" in a packing measure when its difference from
the reference setting is below 2x the seed-to-seed noise; it "changes the answer" otherwise.
Collision measures are deterministic (no seed noise): they are reported as errors against the
exact Kuwabara-Kono collision and take no part in the verdict.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from contactnet.atomic import atomic_path, write_text_atomic
from contactnet.engines.run_folder import write_json_atomic
from contactnet.study.results import FAILED, SETUP_FAILED, TaskResult
from contactnet.study.runner import find_setting, results_of_kind
from contactnet.study.grid import PARAMETERS, Axis, Point, point_label, reference_setting, setting_of
from contactnet.study.metrics import (DETECTION_POWER, FREE_NOISE_FACTOR, SINGLE_CONTACT_TOLERANCE, Verdict,
                                     detectable_difference, judge, map_l1, not_free_because, pooled_pair_distance,
                                     pooled_seed_std, profile_rms, relative_error)

# Scalars of the analysis summary compared between settings: (column, summary key, label).
PACKING_SCALARS = (("packing_fraction_core", "packing_fraction_core", "packing fraction (core)"),
                   ("coordination_number", "coordination_number", "coordination number"),
                   ("mean_force", "mean_force", "mean contact force [N]"))
DISTANCES = (("theta_profile_rms", profile_rms, "P(θ) profile RMS"), ("map_l1", map_l1, "P map L1"))


def _p_map(result: TaskResult, study_dir: Path) -> np.ndarray | None:
    rel = result.maps
    if not rel:
        return None
    path = study_dir / "points" / result.key / rel
    try:
        with np.load(path) as z:
            return np.asarray(z["P"], float)
    except (OSError, KeyError):
        return None


def _reference_point(point: Point, ref: Point) -> Point:
    """The reference point a point is compared with: the reference setting, same seed."""
    out = dict(ref)
    if "seed" in point:
        out["seed"] = point["seed"]
    return out


def _summary_value(result: TaskResult | None, name: str) -> Any:
    return getattr(result.summary, name) if result is not None and result.summary is not None else None


def _collision_value(result: TaskResult | None, name: str) -> Any:
    return getattr(result.collision, name) if result is not None and result.collision is not None else None


FAILED_STATUSES = (FAILED, SETUP_FAILED)
# What made each row (analysis.provenance): engine and version, case and hash, contactnet version.
PROVENANCE_COLUMNS = (("engine", "engine"), ("engine_version", "engine_version"), ("case", "case_name"),
                      ("case_hash", "case_hash"), ("contactnet_version", "contactnet_version"))


def point_table(results: list[TaskResult], axes: list[Axis], study_dir: Path) -> pd.DataFrame:
    """One row per packing point: its settings, cost, collision accuracy and packing answer,
    with differences from the reference point of the same seed, and its provenance."""
    ref = reference_setting(axes)
    packing = results_of_kind(results, "packing")
    by_point = {tuple(sorted(r.point.items())): r for r in packing}
    ref_collision = find_setting(results, ref)
    rows = []
    for r in packing:
        row: dict[str, Any] = {"key": r.key, "label": r.label, "setting": point_label(setting_of(r.point))}
        for a in axes:
            row[a.name] = r.point[a.name]
        row.update(above_limit=r.above_limit, status=r.status, message=r.message,
                   timestep_tR=r.timestep_rayleigh_fraction, timestep_limit_tR=r.timestep_limit_fraction,
                   timestep_s=r.timestep, damping_factor=r.damping_factor,
                   wall_time_s=r.wall_time, steps=r.steps, n_particles=r.n_particles,
                   atom_steps_per_s=r.atom_steps_per_s)
        col = find_setting(results, setting_of(r.point))
        for name in ("restitution", "exact_restitution", "restitution_error", "peak_overlap",
                     "exact_peak_overlap", "peak_overlap_error", "energy_error"):
            row[name] = _collision_value(col, name)
        row["collision_wall_time_s"] = col.wall_time if col else None
        for name in ("restitution", "peak_overlap"):
            row[f"{name}_vs_ref"] = relative_error(row[name], _collision_value(ref_collision, name))
        for column, key, _ in PACKING_SCALARS:
            row[column] = _summary_value(r, key)
        row["n_contacts"] = _summary_value(r, "n_contacts")
        rp = by_point.get(tuple(sorted(_reference_point(r.point, ref).items())))
        p_map, p_ref = _p_map(r, study_dir), (_p_map(rp, study_dir) if rp else None)
        for column, distance, _ in DISTANCES:
            row[column] = distance(p_map, p_ref) if p_map is not None and p_ref is not None else None
        for column, key, _ in PACKING_SCALARS:
            ref_value = _summary_value(rp, key)
            row[f"d_{column}"] = (row[column] - ref_value) if row[column] is not None and ref_value is not None else None
        made_by = r.provenance or {}
        for column, key in PROVENANCE_COLUMNS:
            row[column] = made_by.get(key)
        rows.append(row)
    return pd.DataFrame(rows)


def _setting_groups(results: list[TaskResult]) -> dict[str, list[TaskResult]]:
    groups: dict[str, list[TaskResult]] = {}
    for r in results_of_kind(results, "packing"):
        if r.status is None or r.failed:
            continue
        groups.setdefault(point_label(setting_of(r.point)), []).append(r)
    return groups


def noise_levels(results: list[TaskResult], study_dir: Path) -> dict[str, float | None]:
    """Seed-to-seed noise of every packing measure, pooled over the settings."""
    groups = _setting_groups(results)
    noise: dict[str, float | None] = {}
    for column, key, _ in PACKING_SCALARS:
        noise[column] = pooled_seed_std({s: [_summary_value(r, key) for r in rs] for s, rs in groups.items()})
    maps = {s: [m for m in (_p_map(r, study_dir) for r in rs) if m is not None] for s, rs in groups.items()}
    for column, distance, _ in DISTANCES:
        noise[column] = pooled_pair_distance(maps, distance)
    return noise


def _mean(values) -> float | None:
    v = [float(x) for x in values if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return float(np.mean(v)) if v else None


def setting_table(points: pd.DataFrame, noise: dict[str, float | None], axes: list[Axis]) -> pd.DataFrame:
    """One row per setting: mean cost, collision errors, packing differences from the reference
    setting in noise units, and the verdict (free / changes: measures)."""
    ref_label = point_label(reference_setting(axes))
    ok = points[~points["status"].isin(FAILED_STATUSES)] if "status" in points else points
    means = {s: g for s, g in ok.groupby("setting", sort=False)}
    ref = means.get(ref_label)
    ref_wall = _mean(ref["wall_time_s"]) if ref is not None else None
    rows = []
    ref_steps = _mean(ref["steps"]) if ref is not None else None
    for setting, g in points.groupby("setting", sort=False):
        good = g[~g["status"].isin(FAILED_STATUSES)]
        row: dict[str, Any] = {"setting": setting, "seeds": len(g), "above_limit": bool(g["above_limit"].any()),
                               "failed": int(g["status"].isin(FAILED_STATUSES).sum()),
                               "timestep_tR": g["timestep_tR"].iloc[0], "wall_time_s": _mean(good["wall_time_s"]),
                               "steps": _mean(good["steps"]), "atom_steps_per_s": _mean(good["atom_steps_per_s"])}
        row["speedup_vs_ref"] = (ref_wall / row["wall_time_s"]) if ref_wall and row["wall_time_s"] else None
        row["steps_ratio_vs_ref"] = (ref_steps / row["steps"]) if ref_steps and row["steps"] else None
        for name in ("restitution", "restitution_error", "peak_overlap_error", "peak_overlap_vs_ref", "energy_error"):
            row[name] = _mean(g[name])
        verdicts: list[Verdict] = []
        n_ref = int(ref[ref.columns[0]].count()) if ref is not None else 0
        for column, _, _ in PACKING_SCALARS:
            m, mr = _mean(good[column]), (_mean(ref[column]) if ref is not None else None)
            row[column] = m
            verdicts.append(judge(column, None if m is None or mr is None else m - mr, noise.get(column)))
            # the power beside the verdict: what the seeds of this setting and the reference could see
            row[f"{column}_detectable"] = detectable_difference(noise.get(column), int(good[column].count()), n_ref)
        for column, _, _ in DISTANCES:
            verdicts.append(judge(column, _mean(good[column]), noise.get(column)))
        for v in verdicts:
            row[f"{v.measure}_diff"] = v.difference
            row[f"{v.measure}_in_noise"] = (abs(v.difference) / v.noise) if v.free is not None and v.noise else None
        if row["failed"] == len(g):
            message = str(g["message"].iloc[0]) if "message" in g else ""
            row["verdict"] = f"failed: {message}" if message else "failed"
        elif setting == ref_label:
            row["verdict"] = "reference"
        elif all(v.free is None for v in verdicts):
            row["verdict"] = "n/a (one seed)"
        else:
            changed = [v.measure for v in verdicts if v.free is False]
            barred = not_free_because(row["above_limit"], row["restitution_error"])
            if changed:
                row["verdict"] = "changes: " + ", ".join(changed) + (f" ({barred})" if barred else "")
            elif barred:
                row["verdict"] = f"not free: {barred}; no packing change seen"
            else:
                row["verdict"] = "free"
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt(x: Any, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else ""
    return format(x, spec) if isinstance(x, (int, float, np.floating, np.integer)) else str(x)


def _known(x: Any) -> bool:
    return x is not None and not (isinstance(x, float) and math.isnan(x))


def markdown_table(settings: pd.DataFrame, noise: dict[str, float | None], picture: str | None = None) -> str:
    """The study.md text: the table of settings, the noise levels and the rule."""
    head = ("| setting | dt/t_R | above limit | steps | wall time [s] | speed-up (wall, steps) | e error | "
            "overlap vs ref | energy error | Δφ_core /noise | ΔZ /noise | ΔF /noise | P(θ) RMS /noise | "
            "map L1 /noise | verdict | smallest Δφ_core seen |")
    lines = [head, "|" + "|".join(["---"] * (head.count("|") - 1)) + "|"]
    for _, s in settings.iterrows():
        lines.append("| " + " | ".join([
            str(s["setting"]), _fmt(s["timestep_tR"]), "above limit" if s["above_limit"] else "",
            _fmt(s["steps"], ".0f"), _fmt(s["wall_time_s"], ".1f"),
            (f"{s['speedup_vs_ref']:.2f}×, {s['steps_ratio_vs_ref']:.2f}×"
             if _known(s["speedup_vs_ref"]) and _known(s["steps_ratio_vs_ref"]) else "–"),
            _fmt(s["restitution_error"], ".1%"), _fmt(s["peak_overlap_vs_ref"], ".1%"), _fmt(s["energy_error"], ".1e"),
            _fmt(s.get("packing_fraction_core_in_noise"), ".2f"), _fmt(s.get("coordination_number_in_noise"), ".2f"),
            _fmt(s.get("mean_force_in_noise"), ".2f"), _fmt(s.get("theta_profile_rms_in_noise"), ".2f"),
            _fmt(s.get("map_l1_in_noise"), ".2f"), str(s["verdict"]),
            _fmt(s.get("packing_fraction_core_detectable"), ".2g")]) + " |")
    noise_text = ", ".join(f"{k} {_fmt(v)}" for k, v in noise.items())
    out = []
    if picture:
        out.append(f"![accuracy against cost]({picture})\n")
    out.append("\n".join(lines))
    out.append(f"\nRule: a setting is **free** when every packing measure differs from the reference setting "
               f"by less than {FREE_NOISE_FACTOR:g}× the seed-to-seed noise (columns '/noise'; free means < "
               f"{FREE_NOISE_FACTOR:g}); otherwise it **changes the answer** in the measures named (φ_core: packing fraction of the "
               f"core; Z: mean coordination number; F: mean normal contact force; P(θ) RMS and map L1: distance "
               f"of a run's θ profile and P map from the reference setting's run of the same seed). Seed-to-seed "
               f"noise (pooled standard deviation over seeds; for the map distances, the mean distance between two "
               f"seeds of one setting): {noise_text}. e error and energy error (|e²−1| with c = 0) are the engine's "
               "single collision against the exact Kuwabara-Kono integration at the point's own material; "
               "'overlap vs ref' compares its peak overlap with the reference setting's. Speed-up is the reference "
               "wall time over the setting's. "
               f"A setting above the time-step stability limit, or whose single collision misses the exact "
               f"restitution by more than {SINGLE_CONTACT_TOLERANCE:.0%}, is never free. 'Smallest Δφ_core seen' "
               f"is the power beside the verdict: the smallest true change of the core packing fraction this "
               f"rule would flag with {DETECTION_POWER:.0%} probability at these seed counts ("
               f"{FREE_NOISE_FACTOR:g}·noise + z·noise·sqrt(1/n + 1/n_ref)); 'free' means no change of that "
               "size, not no change.")
    return "\n".join(out) + "\n"


def pareto_front(cost: list[float], error: list[float]) -> list[int]:
    """Indices of the points no other point beats in both cost and error, by rising cost."""
    order = sorted(range(len(cost)), key=lambda i: (cost[i], error[i]))
    front, best = [], math.inf
    for i in order:
        if error[i] < best:
            front.append(i)
            best = error[i]
    return front


def provenance_text(results: list[TaskResult]) -> str:
    """One line naming what made a study's results: engine and version (from the packing runs'
    records), case, the hash of the point cases (or their count), contactnet version."""
    from contactnet import __version__
    made = [r.provenance for r in results if r.provenance]
    engines = sorted({f"{m['engine']} {m['engine_version']}" for m in made if m.get("engine_version")}
                     or {str(m.get("engine")) for m in made})
    cases = sorted({str(m.get("case_name")) for m in made})
    hashes = sorted({str(m.get("case_hash")) for m in made})
    hash_text = hashes[0] if len(hashes) == 1 else f"{len(hashes)} point case hashes"
    return (f"contactnet {__version__}: engine {', '.join(engines) or 'unknown'}; "
            f"case {', '.join(cases) or 'unknown'} ({hash_text})")


def pareto_figure(points: pd.DataFrame, noise: dict[str, float | None], path: Path,
                  reference_label: str | None = None, footer: str | None = None) -> None:
    """Error against wall time, one marker per point, labelled by setting; the Pareto front of
    each panel (setting means) drawn as a line and 2x the seed-to-seed noise as a dotted line
    where it is known. The reference setting is left out of the panels of distances to it."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [("restitution_error", "restitution error vs exact KK", None,
               "|e − e_exact| / e_exact  [–]"),
              ("theta_profile_rms", "P(θ) profile RMS vs reference", "theta_profile_rms",
               "RMS of ΔP(θ) per sr  [units of 1/4π]"),
              ("d_packing_fraction_core", "|Δ packing fraction (core)| vs reference", "packing_fraction_core",
               "|Δφ_core|  [–]")]
    fig, axs = plt.subplots(1, len(panels), figsize=(13, 4.2))
    settings = list(dict.fromkeys(points["setting"]))
    colours = plt.cm.viridis(np.linspace(0, 0.9, max(len(settings), 1)))
    for ax, (column, title, noise_key, ylabel) in zip(axs, panels):
        xs, ys = [], []
        for k, s in enumerate(settings):
            if noise_key and s == reference_label:
                continue    # its distance to itself is 0: nothing to draw on a log axis
            g = points[(points["setting"] == s) & points[column].notna() & points["wall_time_s"].notna()]
            if g.empty:
                continue
            y = g[column].abs().astype(float)
            x = g["wall_time_s"].astype(float)
            marker = "x" if bool(g["above_limit"].any()) else "o"
            ax.scatter(x, np.maximum(y, 1e-6), color=colours[k], marker=marker, label=s)
            ax.annotate(s, (x.mean(), max(float(y.mean()), 1e-6)), fontsize=7, xytext=(4, 3),
                        textcoords="offset points")
            xs.append(float(x.mean()))
            ys.append(max(float(y.mean()), 1e-6))
        if xs:
            front = pareto_front(xs, ys)
            ax.plot([xs[i] for i in front], [ys[i] for i in front], "k--", lw=0.8)
        if noise_key and noise.get(noise_key):
            line = ax.axhline(FREE_NOISE_FACTOR * noise[noise_key], color="grey", lw=0.8, ls=":",
                              label=f"{FREE_NOISE_FACTOR:g}× seed noise")
            ax.legend(handles=[line], fontsize=6, loc="lower left")
        from contactnet.analysis.plots import log_axes_with_labels
        log_axes_with_labels(ax)
        ax.set_xlabel("wall time per run [s]")
        ax.set_ylabel(ylabel, fontsize=8)
        ax.set_title(title, fontsize=9)
    axs[0].legend(fontsize=6, loc="best")
    fig.suptitle("What accuracy costs (one marker per run; x = above the time-step limit; dashed: Pareto front)",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0.03 if footer else 0.0, 1, 1))
    if footer:
        from contactnet.analysis.plots import add_footer
        add_footer(fig, footer)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)


def write_outputs(results: list[TaskResult], axes: list[Axis], study_dir: Path) -> dict[str, Path]:
    """Write study.csv, study_settings.csv, study.md, pareto.png and noise.json; return their paths."""
    study_dir = Path(study_dir)
    points = point_table(results, axes, study_dir)
    noise = noise_levels(results, study_dir)
    settings = setting_table(points, noise, axes)
    paths = {"csv": study_dir / "study.csv", "settings_csv": study_dir / "study_settings.csv",
             "md": study_dir / "study.md", "figure": study_dir / "pareto.png", "noise": study_dir / "noise.json"}
    for key, frame in (("csv", points), ("settings_csv", settings)):
        with atomic_path(paths[key]) as tmp:
            frame.to_csv(tmp, index=False)
    made_by = provenance_text(results)
    pareto_figure(points, noise, paths["figure"], point_label(reference_setting(axes)), made_by)
    write_text_atomic(paths["md"], markdown_table(settings, noise, paths["figure"].name) + f"\nProvenance: {made_by}\n")
    write_json_atomic(paths["noise"], noise)
    return paths


__all__ = ["point_table", "setting_table", "noise_levels", "markdown_table", "pareto_front", "pareto_figure",
           "write_outputs", "PARAMETERS"]
