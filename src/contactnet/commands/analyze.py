"""`contactnet analyze PATH... -o DIR`: contact-network maps, statistics, figures and exports.

PATH is a run folder (its run.json says where the dumps are), or dump files and glob patterns
(quote them): atom dumps (`ITEM: ATOMS`) and pair dumps (`ITEM: ENTRIES`) may be mixed, each
file is recognised by its content. Without a pair dump, contacts are found from positions.
Only particle-particle contacts are mapped (as in the paper): contacts with walls and the
floor are not in pair/gran/local and are not counted in coordination numbers either.
`--frames all|START:STOP:STEP` analyses many frames instead, as a time series
(analysis.timeseries: a table, a figure and ParaView .pvd series).
"""

from __future__ import annotations

import argparse
import math

from contactnet.analysis.contacts import CONTACT_SOURCES, DEFAULT_RELATIVE_TOLERANCE, FORCE_SOURCES
from contactnet.analysis.stats import RATTLER_MIN_CONTACTS
from contactnet.analysis.voronoi_choice import VORONOI_AUTO_LIMIT, VORONOI_CHOICES
from contactnet.errors import ContactnetError
from contactnet.commands import at_least
from contactnet.commands.common_options import add_bins, add_out
from contactnet.physics import MODULUS_FORMULAS


def _frame(text: str) -> str | int:
    if text == "last":
        return text
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frame takes 'last' or a timestep, not {text!r}") from None


def _finite(text: str, option: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{option} takes a number, not {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{option} takes a finite number, not {text!r}")
    return value


def _tolerance(text: str) -> float | str:
    """--tolerance: 'print' or a relative tolerance >= 0."""
    if text == "print":
        return text
    value = _finite(text, "--tolerance")
    if value < 0:
        raise argparse.ArgumentTypeError(f"--tolerance takes a relative tolerance >= 0 or 'print', not {text!r}")
    return value


def _radius(text: str) -> float:
    """--radius: a particle radius in metres, finite and > 0."""
    value = _finite(text, "--radius")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"--radius takes a radius in metres > 0, not {text!r}")
    return value


def _container(text: str):
    from contactnet.analysis.stats import ContainerGeometry
    from contactnet.case.model import CONTAINER_SHAPES

    shape, _, size = text.partition(":")
    try:
        half_width = float(size)
    except ValueError:
        half_width = -1.0
    if shape not in CONTAINER_SHAPES or not half_width > 0:
        raise argparse.ArgumentTypeError(f"--container takes cuboid:HALF_SIDE or cylinder:RADIUS in metres, "
                                         f"not {text!r}")
    return ContainerGeometry.from_geometry(shape, half_width, assumed="given (--container)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("paths", nargs="+", metavar="PATH",
                        help="a run folder, or atom and pair dump files / quoted glob patterns")
    add_out(parser, "output folder (default: RUN/analysis for a run folder; required for files)")
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--frame", type=_frame, default="last", metavar="last|STEP",
                       help="which timestep to analyse (default: the last one both dumps have)")
    which.add_argument("--frames", default=None, metavar="all|START:STOP:STEP",
                       help="a time series over frames: START, STOP are timesteps (both included, either "
                            "may be left out), STEP takes every STEP-th frame; writes timeseries.csv/.png, "
                            "particles.pvd and contacts.pvd (no per-frame figures, no bootstrap)")
    parser.add_argument("--modulus", choices=MODULUS_FORMULAS, default=None,
                        help="effective modulus of the elastic law for forces from overlaps: standard "
                             "(Hertz) or paper (the paper's printed formula); default: the run's case, "
                             "else standard, as a case that names none")
    parser.add_argument("--contacts-from", choices=CONTACT_SOURCES, default="auto",
                        help="pairs: the solver's pair dump; positions: |xj-xi| <= Ri+Rj+tol; "
                             "auto: pairs when a pair dump is given")
    parser.add_argument("--pair-keywords", default=None, metavar="pos,id,force,...",
                        help="the pair/gran/local keywords of the pair dump "
                             "(default: from run.json, else pos,id,force,force_normal,delta)")
    parser.add_argument("--radius", type=_radius, default=None, help="particle radius [m] when the dump has none")
    parser.add_argument("--skip-incomplete", action="store_true",
                        help="skip a truncated last frame instead of failing")
    parser.add_argument("--force-from", choices=FORCE_SOURCES, default="auto",
                        help="dump: |force_normal| of the pair dump; overlap: elastic k·delta^1.5")
    parser.add_argument("--tolerance", type=_tolerance, default=DEFAULT_RELATIVE_TOLERANCE, metavar="REL|print",
                        help="contact tolerance for --contacts-from positions, relative to the diameter; "
                             "'print' covers positions printed with %%g's 6 digits")
    add_bins(parser)
    parser.add_argument("--bootstrap", type=at_least(2), default=200, metavar="N",
                        help="bootstrap resamples for the noise (at least 2: the noise is their std)")
    parser.add_argument("--seed", type=at_least(0), default=1, help="seed of the bootstrap (a whole number >= 0)")
    parser.add_argument("--container", type=_container, default=None, metavar="cuboid:H|cylinder:R",
                        help="container for the core packing fraction, floor z = 0 and axis x = y = 0: "
                             "cuboid half side H or cylinder radius R in metres (default: from run.json, "
                             "else the particles' bounding box)")
    parser.add_argument("--rattler-threshold", type=at_least(0), default=RATTLER_MIN_CONTACTS, metavar="K",
                        help="a particle with fewer than K contacts is a rattler, removed iteratively for the "
                             "mechanical coordination number Z_m (default %(default)s; recorded in summary.json)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG/PDF figures")
    parser.add_argument("--voronoi", choices=VORONOI_CHOICES, default="auto",
                        help=f"the Voronoi packing fraction: auto computes it up to {VORONOI_AUTO_LIMIT:,} particles "
                             "(above, voro++ takes most of the analysis), on and off always and never")


def _number(value: float, spec: str) -> str:
    """A summary number, or 'undefined' for the NaN of an empty network (no contacts)."""
    return "undefined" if value is None or not math.isfinite(value) else format(value, spec)


def _print_summary(result, out_dir) -> None:
    s = result.summary
    rows = [
        ("timestep", s["timestep"]),
        ("particles", s["n_particles"]),
        ("contacts", f"{s['n_contacts']} ({s['source']}, forces: {s['force_source']})"),
        ("coordination Z", f"{s['coordination_number']:.3f}"),
        ("Z without rattlers", f"{s['coordination_number_without_rattlers']:.3f} ({s['n_rattlers']} rattlers, "
                               f"fewer than {s['rattler_threshold']} contacts)"),
        ("packing fraction (core)", "n/a" if s["packing_fraction_core"] is None else f"{s['packing_fraction_core']:.4f}"),
        ("fabric eigenvalues", " ".join(_number(v, ".4f") for v in s["fabric_eigenvalues"])),
        ("fabric anisotropy a", _number(s["fabric_anisotropy"], ".4f")),
        ("equator fraction 80-100°", f"{_number(s['equator_fraction'], '.4f')} (isotropic 0.1736)"),
        ("map noise: mean std of P", f"{s['noise']['P_std_mean']:.3g} (mean P {s['noise']['P_mean']:.3g})"),
        ("output", str(out_dir)),
    ]
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")
    for note in result.notes:
        print(f"note: {note}")


def main(args: argparse.Namespace) -> int:
    from pathlib import Path

    from contactnet.analysis.pipeline import analyze
    from contactnet.engines.run_folder import is_run_folder

    run_folder = len(args.paths) == 1 and is_run_folder(Path(args.paths[0]))
    if args.out is None and not run_folder:
        raise ContactnetError("no output folder given", "-o", "add -o DIR (only a run folder has a default)")
    out_dir = args.out if args.out else Path(args.paths[0]) / "analysis"
    keywords = [k.strip() for k in args.pair_keywords.split(",") if k.strip()] if args.pair_keywords else None
    modulus = {} if args.modulus is None else {"modulus_formula": args.modulus}
    kw = {}
    if args.container is not None:
        kw["container"] = args.container
    kw["relative_tolerance"] = args.tolerance
    kw["rattler_threshold"] = args.rattler_threshold
    kw["voronoi"] = args.voronoi
    if args.frames is not None:
        return _series(args, out_dir, keywords, {**kw, **modulus})
    result = analyze(args.paths, out_dir, frame=args.frame, contacts_from=args.contacts_from,
                     pair_keywords=keywords, radius=args.radius, skip_incomplete=args.skip_incomplete,
                     force_from=args.force_from, bins_deg=args.bins, bootstrap=args.bootstrap, seed=args.seed,
                     figures=not args.no_figures, **kw, **modulus)
    _print_summary(result, out_dir)
    return 0



def _series(args: argparse.Namespace, out_dir, keywords, kw: dict) -> int:
    """`--frames`: the time series of analysis.timeseries, and a short account of it."""
    from contactnet.analysis.timeseries import analyze_series

    series = analyze_series(args.paths, out_dir, frames=args.frames, contacts_from=args.contacts_from,
                            pair_keywords=keywords, radius=args.radius, skip_incomplete=args.skip_incomplete,
                            force_from=args.force_from, bins_deg=args.bins, seed=args.seed,
                            figures=not args.no_figures, **kw)
    steps = series.table["timestep"]
    print(f"{'frames':<14} {len(steps)} (steps {steps.iloc[0]} to {steps.iloc[-1]})")
    for name, path in series.files.items():
        print(f"{name:<14} {path}")
    for note in series.notes:
        print(f"note: {note}")
    return 0
