"""The on-disk collision cache (physics.collision_cache): a hit gives the very floats a fresh
integration gives, anything that determines them (an input, our sources, the libraries) misses,
and with the cache warm `contactnet check` imports no scipy at all (sys.modules of the process:
deterministic, not timed; the time is benchmarks/bench_command_startup.py's)."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from contactnet import physics
from contactnet.case.materials import RAPESEED
from contactnet.physics import collision, collision_cache

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "cases" / "smoke" / "cylinder_in_volume.toml"
HEAVY = ("scipy", "pandas", "numba", "matplotlib", "meshio", "jinja2")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.delenv(collision_cache.NO_CACHE_ENV, raising=False)
    monkeypatch.setenv(collision_cache.CACHE_DIR_ENV, str(tmp_path / "cache"))
    return tmp_path / "cache" / "collisions"


def _pair():
    return physics.contact_law("pair", RAPESEED, RAPESEED, 0.001, 0.3, "paper")


def _no_integration(*args, **kwargs):
    raise AssertionError("integrated although the result was cached")


def test_a_hit_is_the_fresh_integration_exactly_and_does_not_integrate(cache, monkeypatch):
    law = _pair()
    fresh = physics.kuwabara_kono_collision(law, 0.3)
    assert len(list(cache.iterdir())) == 1
    monkeypatch.setattr(collision, "integrate_collision", _no_integration)
    hit = physics.kuwabara_kono_collision(law, 0.3)
    assert hit == fresh                                  # dataclass equality: every float bit for bit
    assert [type(x) for x in dataclasses.astuple(hit)] == [type(x) for x in dataclasses.astuple(fresh)]


@pytest.mark.parametrize("change", ["speed", "law", "limit_force", "rtol"])
def test_any_changed_input_misses(cache, change):
    law = _pair()
    physics.kuwabara_kono_collision(law, 0.3)
    speed, limit_force, rtol = 0.3, True, 1e-12
    if change == "speed":
        speed = 0.3 + 1e-15                              # one ulp-scale change of a float is another key
    elif change == "law":
        law = dataclasses.replace(law, c=law.c * (1 + 1e-15))
    elif change == "limit_force":
        limit_force = False
    else:
        rtol = 1e-10
    assert collision_cache.lookup("kuwabara_kono_collision", (*dataclasses.astuple(law), speed, limit_force, rtol)) is None
    physics.kuwabara_kono_collision(law, speed, limit_force=limit_force, rtol=rtol)
    assert len(list(cache.iterdir())) == 2


def test_a_changed_producer_misses(cache, monkeypatch):
    # a changed integrator, contact law or scipy gives another producer digest: the old entry is not read
    law = _pair()
    physics.kuwabara_kono_collision(law, 0.3)
    monkeypatch.setattr(collision_cache, "_producer", lambda: "another scipy")
    monkeypatch.setattr(collision, "integrate_collision", _no_integration)
    with pytest.raises(AssertionError, match="integrated although"):
        physics.kuwabara_kono_collision(law, 0.3)


def test_off_and_unwritable_caches_change_nothing(tmp_path, monkeypatch):
    law = _pair()
    monkeypatch.setenv(collision_cache.NO_CACHE_ENV, "1")
    monkeypatch.setenv(collision_cache.CACHE_DIR_ENV, str(tmp_path / "off"))
    off = physics.kuwabara_kono_collision(law, 0.3)
    assert not (tmp_path / "off").exists()
    monkeypatch.delenv(collision_cache.NO_CACHE_ENV)
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv(collision_cache.CACHE_DIR_ENV, str(blocker / "cache"))   # mkdir fails: skipped
    assert physics.kuwabara_kono_collision(law, 0.3) == off


def test_a_damaged_entry_is_a_miss(cache):
    law = _pair()
    fresh = physics.kuwabara_kono_collision(law, 0.3)
    (entry,) = cache.iterdir()
    entry.write_text("{not json")
    assert physics.kuwabara_kono_collision(law, 0.3) == fresh
    assert json.loads(entry.read_text())["values"]       # rewritten whole


def test_hertz_input_restitution_is_cached_exactly(cache, monkeypatch):
    law = _pair()      # the calibration of test_physics_limits: a reachable target of 0.5
    y_star = physics.effective_modulus(RAPESEED, RAPESEED, "standard")
    fresh = physics.hertz_input_restitution(law, y_star, 0.5, 1.0)
    monkeypatch.setattr(collision, "hertz_model_collision", _no_integration)
    assert physics.hertz_input_restitution(law, y_star, 0.5, 1.0) == fresh
    with pytest.raises(AssertionError, match="integrated although"):     # another target is another key
        physics.hertz_input_restitution(law, y_star, 0.5 + 1e-12, 1.0)


def _check_modules(env: dict[str, str]) -> tuple[str, list[str]]:
    code = ("import sys, json\nfrom contactnet import cli\nstatus = cli.main(['check', sys.argv[1]])\n"
            "print(json.dumps([status, sorted(sys.modules)]))")
    done = subprocess.run([sys.executable, "-c", code, str(SMOKE)], capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    status, loaded = json.loads(done.stdout.splitlines()[-1])
    assert status == 0
    return "\n".join(done.stdout.splitlines()[:-1]), loaded


def test_check_with_a_warm_cache_imports_no_heavy_library_and_prints_the_same(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), collision_cache.CACHE_DIR_ENV: str(tmp_path)}
    env.pop(collision_cache.NO_CACHE_ENV, None)
    cold_text, cold = _check_modules(env)                # integrates, fills the cache
    assert "scipy.integrate" in cold
    # what only a mixture, a mesh file, a run or an analysis needs stays out even then
    # (scipy.spatial comes in with scipy.integrate, through scipy.optimize)
    assert [m for m in ("scipy.stats", "meshio", "jinja2", "pandas", "numba", "matplotlib")
            if m in cold] == []
    warm_text, warm = _check_modules(env)
    assert [m for m in HEAVY if m in warm] == []
    assert warm_text == cold_text                        # the cached numbers print the same report


def test_the_cache_keeps_the_newest_entries_and_removes_the_oldest(cache, monkeypatch):
    # a bound instead of years of growth: beyond KEEP_ENTRIES the least recently written go
    monkeypatch.setattr(collision_cache, "KEEP_ENTRIES", 3)
    for k in range(5):
        monkeypatch.setattr(collision_cache, "_pruned", False)     # each store as in a new process
        collision_cache.store("test", (float(k),), [float(k)])
        path = collision_cache._path(cache, collision_cache._key_text("test", (float(k),)))
        os.utime(path, (1000.0 + k, 1000.0 + k))                  # written in order, one second apart
    kept = [k for k in range(5) if collision_cache.lookup("test", (float(k),)) is not None]
    assert kept == [2, 3, 4] and len(list(cache.glob("*.json"))) == 3
