"""What one analysis of a frame computed (AnalysisResult): the pipeline fills it, the outputs
write its files, the Python API and the time series read it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from contactnet.analysis.contacts import ContactSet
from contactnet.analysis.measures import NetworkMeasures
from contactnet.analysis.mixture import MixtureMeasures
from contactnet.analysis.projection import ContactMap
from contactnet.analysis.provenance import Provenance
from contactnet.analysis.stats import ContainerGeometry, Coordination, Fabric, MapNoise, PackingProfile, ThetaProfile
from contactnet.analysis.walls import WallAnalysis
from contactnet.io.frames import AtomFrame


@dataclass
class AnalysisResult:
    """Everything one analysis computed, and the files it wrote (name -> path)."""

    atoms: AtomFrame
    contacts: ContactSet
    map: ContactMap
    coordination: Coordination
    packing: PackingProfile | None
    fabric: Fabric
    theta_profile: ThetaProfile
    equator_fraction: float
    noise: MapNoise
    summary: dict[str, Any]
    files: dict[str, Path] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    provenance: Provenance | None = None
    measures: NetworkMeasures | None = None
    mixture: MixtureMeasures | None = None
    walls: WallAnalysis | None = None
    tangential_force: np.ndarray | None = None    # (M, 3) on particle j, from the solver's force (vtk_scene)
    container: ContainerGeometry | None = None
