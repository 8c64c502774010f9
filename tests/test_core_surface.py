"""The core's top from the free surface, not the highest particle (issue 18): a heap of loose
spheres on a flat bed must not lower the core packing fraction.

Known answer: a simple-cubic bed 10 x 10 x 12 diameters (fraction π/6 everywhere) in a cuboid of
half width 5 d; the core is 2 d from the walls (a 6 d square, 36 columns of 1 d) and ends 2 d
below the bed's surface, at 10 d, so its fraction is π/6 to float rounding. On top sits a
cone-shaped heap 6 layers high, each site of it filled with probability 0.3 (a loose packing),
covering the columns within 2 d of the axis: 12 of the 36 core columns, fewer than the half
that would lift the (median) surface. Taking the core top 2 d below the highest particle (the heap's
apex, 18 d) would put 6 d of it in a "core" that reaches 16 d.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contactnet.analysis.stats import ContainerGeometry, packing_profile
from contactnet.io.frames import AtomFrame

from test_analysis_lattices import D, simple_cubic

BED_LAYERS = 12
HEAP_LAYERS = 6


def heaped_bed(seed: int) -> AtomFrame:
    bed = simple_cubic(10)
    layers = [bed.positions[bed.positions[:, 2] < 10 * D]]      # simple_cubic(10) has 10 layers
    top = bed.positions[bed.positions[:, 2] == bed.positions[:, 2].max()]
    for k in range(BED_LAYERS - 10):                          # two more full layers: 12 d of bed
        layers.append(top + [0.0, 0.0, (k + 1) * D])
    rng = np.random.default_rng(seed)
    for level in range(HEAP_LAYERS):
        radius = 2.0 * D * (1.0 - level / HEAP_LAYERS)
        sites = top + [0.0, 0.0, (BED_LAYERS - 9 + level) * D]
        near = np.hypot(sites[:, 0], sites[:, 1]) <= radius
        keep = near & (rng.uniform(size=len(sites)) < 0.3)
        layers.append(sites[keep])
    layers.append(top[[np.argmin(np.hypot(top[:, 0], top[:, 1]))]] + [0.0, 0.0, (BED_LAYERS - 9 + HEAP_LAYERS) * D])
    positions = np.vstack(layers)
    n = len(positions)
    return AtomFrame(0, np.arange(1, n + 1), positions, np.full(n, D / 2), velocities=np.zeros((n, 3)))


def test_heap_does_not_enter_the_core():
    frame = heaped_bed(seed=1)
    assert frame.positions[:, 2].max() + D / 2 == pytest.approx((BED_LAYERS + HEAP_LAYERS + 1) * D)
    profile = packing_profile(frame, ContainerGeometry.from_geometry("cuboid", 5 * D))
    assert profile.core_top_from == "surface"
    assert profile.core_z == pytest.approx((2 * D, (BED_LAYERS - 2) * D))
    # only float rounding: the core is whole lattice cells (as in test_stats' flat box)
    assert profile.core_fraction == pytest.approx(math.pi / 6, rel=1e-12)


def test_one_missing_surface_sphere_does_not_lower_the_core():
    frame = simple_cubic(10)
    top = np.flatnonzero(frame.positions[:, 2] == frame.positions[:, 2].max())
    keep = np.ones(frame.n, dtype=bool)
    centre = top[np.argmin(np.hypot(frame.positions[top, 0], frame.positions[top, 1]))]
    keep[centre] = False       # a dent of one sphere at the surface, inside the core's columns
    dented = AtomFrame(0, frame.ids[keep], frame.positions[keep], frame.radii[keep], velocities=np.zeros((keep.sum(), 3)))
    profile = packing_profile(dented, ContainerGeometry.from_geometry("cuboid", 5 * D))
    assert profile.core_z == pytest.approx((2 * D, 8 * D))


def test_a_bed_too_shallow_for_a_core_below_its_surface_says_so():
    # 4 layers of simple cubic bed (surface 4 d, no core between 2 d and 4 d - 2 d) and one
    # sphere on top (highest top 5 d): the old rule's core, 2 d to 3 d, is kept and labelled
    bed = simple_cubic(10)
    four = bed.positions[bed.positions[:, 2] < 4 * D]
    extra = four[[np.argmax(four[:, 2])]] + [0.0, 0.0, D]
    positions = np.vstack([four, extra])
    frame = AtomFrame(0, np.arange(1, len(positions) + 1), positions, np.full(len(positions), D / 2),
                      velocities=np.zeros((len(positions), 3)))
    profile = packing_profile(frame, ContainerGeometry.from_geometry("cuboid", 5 * D))
    assert profile.core_top_from == "highest particle"
    assert profile.core_z == pytest.approx((2 * D, 3 * D))
