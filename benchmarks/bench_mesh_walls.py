"""What mesh walls cost against primitive walls in LIGGGHTS, on the paper's cylinder filled in
volume (3000 spheres, 20.6 d wide) for a fixed simulated time (default 0.25 s, about a minute a run).

Both runs use the same case but container.walls; the cost is the engine's loop time per step
(run.json engine_time / steps), so a run that settles earlier is not favoured. Run:
    PYTHONPATH=src python benchmarks/bench_mesh_walls.py [--time 0.25] [--out /tmp/bench_mesh_walls]

Measured here (one core each, the 2-core machine shared with other work, 29692 steps each):
primitive 1296 us/step, mesh 1791 us/step, mesh / primitive = 1.38.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

CASE = Path(__file__).resolve().parents[1] / "cases" / "paper" / "cylinder_in_volume.toml"


def variant(text: str, walls: str, max_time: float) -> str:
    text = re.sub(r"^max_time\s*=.*$", f"max_time = {max_time}", text, flags=re.M)
    return text.replace('shape = "cylinder"\n', f'shape = "cylinder"\nwalls = "{walls}"\n', 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--time", type=float, default=0.25, help="simulated seconds per run")
    ap.add_argument("--out", type=Path, default=Path("/tmp/bench_mesh_walls"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    per_step = {}
    for walls in ("primitive", "mesh"):
        case = args.out / f"{walls}.toml"
        case.write_text(variant(CASE.read_text(), walls, args.time))
        run = args.out / walls
        subprocess.run([sys.executable, "-m", "contactnet.cli", "run", str(case), "-o", str(run), "--force",
                        "--no-analyze", "--no-progress"], stdout=subprocess.DEVNULL)   # a time limit exits 1: expected
        record = json.loads((run / "run.json").read_text())
        per_step[walls] = float(record["engine_time"]) / int(record["steps"])
        print(f"{walls:9s}: {record['steps']} steps, loop {float(record['engine_time']):.2f} s, "
              f"{1e6 * per_step[walls]:.1f} us/step, status {record['status']}")
    print(f"mesh / primitive cost per step: {per_step['mesh'] / per_step['primitive']:.3f}")


if __name__ == "__main__":
    main()
