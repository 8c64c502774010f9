"""Write the STL meshes of the hopper-silo example cases (run from anywhere):

    PYTHONPATH=src python cases/examples/make_hopper.py

hopper_silo.stl:       a silo 40 mm across and 100 mm high whose conical hopper (30 mm high)
                       narrows to a closed outlet plate 10 mm across; drawn in millimetres.
hopper_silo_smoke.stl: the same shape at 24 mm across and 60 mm high (hopper 15 mm, outlet 8 mm)
                       for the smoke case that the tests run in LIGGGHTS.
"""

from __future__ import annotations

from pathlib import Path

from contactnet.case.container_mesh import hopper_silo_mesh, write_stl

HERE = Path(__file__).resolve().parent
# (file, radius, height, hopper height, outlet radius), all in mm; 32 segments keep the ASCII
# STL under 100 kB (a 32-gon's inscribed radius is cos(π/32) = 0.995 of the circle's)
SILOS = (("hopper_silo.stl", 20.0, 100.0, 30.0, 5.0), ("hopper_silo_smoke.stl", 12.0, 60.0, 15.0, 4.0))
SEGMENTS = 32


def main() -> None:
    for name, radius, height, hopper, outlet in SILOS:
        path = write_stl(HERE / name, hopper_silo_mesh(radius, height, hopper, outlet, segments=SEGMENTS))
        print(f"wrote {path} ({path.stat().st_size / 1024:.1f} kB)")


if __name__ == "__main__":
    main()
