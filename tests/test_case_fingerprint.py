"""The case fingerprint: equal scenes hash equal, any physical change shows, labels do not."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from contactnet.case import load_case
from contactnet.case.fingerprint import case_hash, differences, normalised_case

SMOKE = Path(__file__).resolve().parents[1] / "cases" / "smoke"


def test_a_physical_change_changes_the_hash_and_is_named():
    case = load_case(SMOKE / "cuboid_centric.toml")
    rougher = case.with_changes(particles=replace(case.particles, friction=0.9))
    assert case_hash(case) != case_hash(rougher)
    assert differences(normalised_case(case), normalised_case(rougher)) == [
        f"particles.friction {case.particles.friction} → 0.9"]


def test_renaming_or_moving_a_case_keeps_its_hash(tmp_path):
    case = load_case(SMOKE / "cuboid_centric.toml")
    moved = tmp_path / "my_silo.toml"
    moved.write_text((SMOKE / "cuboid_centric.toml").read_text().replace('name = "cuboid_centric"', 'name = "my_silo"')
                     + "\n# a comment changes the file, not the scene\n")
    other = load_case(moved)
    assert other.name != case.name or other.source != case.source
    assert case_hash(other) == case_hash(case)


def test_defaults_count_as_content(tmp_path):
    """A key spelt out at its default value is the same scene as the key left out."""
    case = load_case(SMOKE / "cuboid_centric.toml")
    text = (SMOKE / "cuboid_centric.toml").read_text()
    explicit = tmp_path / "explicit.toml"
    explicit.write_text(text.replace("[particles]", f"[particles]\nrolling_friction = {case.particles.rolling_friction}", 1))
    assert case_hash(load_case(explicit)) == case_hash(case)


def test_every_smoke_case_hashes_differently():
    hashes = {case_hash(load_case(p)) for p in SMOKE.glob("*.toml")}
    assert len(hashes) == len(list(SMOKE.glob("*.toml")))
