"""Whether an analysis computes the Voronoi packing fraction (--voronoi auto|on|off).

A module without numpy, so that the command line names the choices without loading the analysis.
"""

from __future__ import annotations

from contactnet.errors import ContactnetError

# The Voronoi tessellation (voro++, one core, about linear in N) is one of the largest parts of an
# analysis of a large frame: 40 s of CPU at 1 M particles, a third of the rest of the analysis
# (docs/scaling.md), so --voronoi auto computes it up to this many particles only.
VORONOI_AUTO_LIMIT = 200_000
VORONOI_CHOICES = ("auto", "on", "off")


def voronoi_choice(choice: str, n_particles: int) -> tuple[bool, str | None]:
    """Whether the analysis computes the Voronoi packing, and why not when it does not."""
    if choice not in VORONOI_CHOICES:
        raise ContactnetError(f"unknown Voronoi choice {choice!r}", "--voronoi", "give auto, on or off")
    if choice == "off":
        return False, "no Voronoi packing fraction: --voronoi off"
    if choice == "auto" and n_particles > VORONOI_AUTO_LIMIT:
        return False, (f"no Voronoi packing fraction: {n_particles} particles is more than --voronoi auto's "
                       f"{VORONOI_AUTO_LIMIT} (the tessellation would take most of the analysis); "
                       "--voronoi on computes it")
    return True, None
