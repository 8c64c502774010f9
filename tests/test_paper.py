"""The reproduction's orchestration with substitute engine and analysis (no LIGGGHTS).

The substitutes write what the real ones write (run.json, maps.npz, summary.json, a figure),
from synthetic normals whose claims are known, so the wiring from runs to claims.json and
report.html is tested in a second, independent of the solver.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from contactnet.paper import claims
from contactnet.analysis.export import MAPS_FILE, SUMMARY_FILE, write_maps, write_summary
from contactnet.paper.reproduce import PaperOptions, reproduce, seeded
from contactnet.analysis.projection import project
from contactnet.engines.run_folder import RunRecord, read_record, write_record

from test_claims import close_packed_normals, isotropic_normals

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke"


class FakeBackends:
    """run_case / analyze_run stand-ins: centric fills are crystals, the others isotropic."""

    def __init__(self):
        self.runs: list[tuple[str, int, str]] = []

    def run_case(self, case, out_dir, *, engine, np, force, progress):
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        self.runs.append((case.name, case.seed, case.contact.effective_modulus))
        write_record(out_dir, RunRecord(case.name, str(case.source), case.text, "fake", "0", [], case.seed, {},
                                        status="settled", wall_time=0.5))

    def analyze_run(self, run_dir, out_dir, bins_deg=2.0):
        record = read_record(run_dir)
        seed = record.seed % 10_000
        if "centric" in record.case_name:
            normals = close_packed_normals("fcc", 3000, rotation_deg=seed % 60, jitter_deg=1.0, seed=seed)
        else:
            normals = isotropic_normals(3000, seed)
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        force = np.random.default_rng(seed).uniform(size=len(normals))
        write_maps(out / MAPS_FILE, project(normals, normal_force=force))
        write_summary(out / SUMMARY_FILE, {"n_particles": 300, "n_contacts": len(normals),
                                           "coordination_number": 2 * len(normals) / 300})
        import matplotlib.pyplot as plt
        fig = plt.figure(figsize=(3, 2))
        fig.savefig(out / "network_0.png")
        plt.close(fig)


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    fake = FakeBackends()
    options = PaperOptions(out_dir=out, cases_dir=SMOKE, seeds=2, progress=False)
    result = reproduce(options, run_case=fake.run_case, analyze_run=fake.analyze_run)
    return out, fake, result, options


def test_every_case_and_seed_is_run_with_its_own_seed(reproduction):
    out, fake, result, _ = reproduction
    names = {r.name for r in result.cases}
    assert len(names) == 6
    base = {r.name: r.case.seed for r in result.cases}
    for name, seed0 in base.items():
        assert (name, seed0, "paper") in fake.runs and (name, seed0 + 1000, "paper") in fake.runs
        for k in (0, 1):
            assert (out / "runs" / name / f"seed{k}" / "run.json").is_file()
    # The modulus row's variant: cuboid_in_volume with the standard formula, one seed.
    assert [r for r in fake.runs if r[2] == "standard"] == [("cuboid_in_volume_standard_modulus",
                                                             base["cuboid_in_volume"], "standard")]


def test_claims_json_is_complete(reproduction):
    out, _, result, _ = reproduction
    data = json.loads((out / "claims.json").read_text())
    keys = {c["key"] for c in data["claims"]}
    assert keys == {"equator_excess", "bands", "azimuthal_order", "wall_lines", "ordering",
                    "force_density", "effective_modulus",
                    # the statements about single figures (issue 18)
                    "circles", "strong_spots", "forces_at_concentrations", "equator_weakest",
                    "wall_line_pairs", "cylinder_more_diffuse", "band_strength", "band_spot_offset"}
    for claim in data["claims"]:
        if claim["key"] != "effective_modulus":
            assert set(claim["cells"]) == set(data["cases"])
    assert data["machine"]["nproc"] >= 1 and data["wall_time_s"] > 0
    # Synthetic crystals (centric) have a decided equator excess; each seed was measured.
    eq = {c["key"]: c for c in data["claims"]}["equator_excess"]["cells"]
    assert eq["cylinder_centric"]["verdict"] == claims.REPRODUCED
    assert eq["cylinder_centric"]["n_seeds"] == 2
    az = {c["key"]: c for c in data["claims"]}["azimuthal_order"]["cells"]
    assert az["cylinder_centric"]["verdict"] == claims.REPRODUCED       # hexagonal m = 6


def test_report_refers_to_figures_that_exist(reproduction):
    out, _, _, _ = reproduction
    html = (out / "report.html").read_text()
    import re
    sources = re.findall(r'<img src="([^"]+)"', html)
    assert len(sources) == 7           # comparison sheet + six four-panel figures
    for src in sources:
        assert not src.startswith("/") and (out / src).is_file(), src
    assert "smoke-scale" in html


def test_settled_runs_are_reused(reproduction):
    out, _, _, options = reproduction
    again = FakeBackends()
    reproduce(options, run_case=again.run_case, analyze_run=again.analyze_run)
    assert again.runs == []            # every run.json said settled: nothing rerun


def test_seeds_give_distinct_liggghts_generators():
    # The deck turns a seed into the next three primes; seeds k must not share any of them,
    # or two "seeds" are the same run (found in the first smoke reproduction: seed+1 and
    # seed+2 mapped to identical primes).
    from contactnet.case import load_case
    from contactnet.engines.liggghts.deck import _seeds
    for path in sorted(SMOKE.glob("*.toml")):
        case = load_case(path)
        primes = [set(_seeds(seeded(case, k).seed)) for k in range(5)]
        for a in range(5):
            for b in range(a + 1, 5):
                assert not primes[a] & primes[b], (path.name, a, b)
        assert seeded(case, 0).seed == case.seed and seeded(case, 3).particles == case.particles


def test_a_run_with_another_seed_is_not_reused(tmp_path):
    options = PaperOptions(out_dir=tmp_path, cases_dir=SMOKE, seeds=1, only=("cylinder_dispersed",),
                           modulus_case=None, progress=False)
    first = FakeBackends()
    reproduce(options, run_case=first.run_case, analyze_run=first.analyze_run)
    run_dir = tmp_path / "runs" / "cylinder_dispersed" / "seed0"
    record = read_record(run_dir)
    record.seed += 1      # a folder left by a run with another seed
    write_record(run_dir, record)
    second = FakeBackends()
    reproduce(options, run_case=second.run_case, analyze_run=second.analyze_run)
    assert [r[0] for r in second.runs] == ["cylinder_dispersed"]


def test_a_failing_seed_is_reported_and_the_others_finish(tmp_path):
    fake = FakeBackends()

    def analyze(run_dir, out_dir, bins_deg=2.0):
        if "cuboid_centric" in str(run_dir):
            raise RuntimeError("broken analysis")
        fake.analyze_run(run_dir, out_dir)

    options = PaperOptions(out_dir=tmp_path, cases_dir=SMOKE, seeds=1, modulus_case=None, progress=False,
                           only=("cuboid_centric", "cylinder_centric"))
    reproduce(options, run_case=fake.run_case, analyze_run=analyze)
    data = json.loads((tmp_path / "claims.json").read_text())
    assert any("cuboid_centric seed0: internal error RuntimeError: broken analysis" in s for s in data["not_run"])
    assert data["cases"] == ["cylinder_centric"]           # only measured cases are columns
    assert "left out by --only" in " ".join(data["not_run"])
    assert not (tmp_path / "figures" / "cuboid_centric.png").exists()


def test_run_processes_come_from_the_recorded_command():
    # the report lists each run's np beside its wall time: a run at np 2 is not timed like np 1
    from contactnet.engines.run_folder import RunRecord
    def record(command):
        return RunRecord("c", None, "", "liggghts", "3.8", command, 1, {})
    assert record(["/usr/bin/mpirun", "-np", "2", "--oversubscribe", "liggghts", "-in", "in.deck"]).processes == 2
    assert record(["/usr/bin/liggghts", "-in", "in.deck"]).processes == 1
    assert record([]).processes == 1


def test_parallel_jobs_give_the_same_reproduction(reproduction, tmp_path):
    """--jobs 2 runs whole seeds in worker processes: every seed, the variant included, must
    come back to its own case and slot, so the claims table is the one the serial run gave
    (the fake analysis is deterministic in the seed, so equal means exactly equal)."""
    _, _, serial, options = reproduction
    fake = FakeBackends()
    parallel = reproduce(PaperOptions(out_dir=tmp_path, cases_dir=SMOKE, seeds=2, progress=False, jobs=2),
                         run_case=fake.run_case, analyze_run=fake.analyze_run)
    assert [r.name for r in parallel.cases] == [r.name for r in serial.cases]
    for a, b in zip(parallel.cases + [parallel.variant], serial.cases + [serial.variant]):
        assert [(s.seed_index, s.seed, s.status) for s in a.runs] == [(s.seed_index, s.seed, s.status) for s in b.runs]
    assert parallel.table.to_dict() == serial.table.to_dict()
    assert json.loads((tmp_path / "claims.json").read_text())["command"]["jobs"] == 2


def test_pooled_seeds_are_the_projection_of_all_their_normals():
    # Pooling runs for the comparison sheet must equal projecting every normal together
    # (counts add; P is not the mean of the runs' P when the runs differ in size): exact.
    from contactnet.paper.report import pooled_probability
    a, b = isotropic_normals(700, 1), close_packed_normals("fcc", 1300, rotation_deg=10, jitter_deg=1.0, seed=2)
    pooled, contacts = pooled_probability([project(a), project(b)])
    np.testing.assert_array_equal(pooled, project(np.vstack([a, b])).probability)
    assert contacts == len(a) + len(b)
