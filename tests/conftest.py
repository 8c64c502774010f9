"""Shared test set-up: the `liggghts` marker skips a test where the binary cannot be found.

The binary is looked up the way the runner does (engines.liggghts.find_liggghts: the
CONTACTNET_LIGGGHTS variable, else `liggghts` on PATH), so a test skips exactly when a run
would fail for want of LIGGGHTS, and runs against the binary a user points us to.

CI sets CONTACTNET_REQUIRE_LIGGGHTS=1: there a skipped `liggghts` test (for whatever reason,
a missing binary or a skip inside the test) is reported as a failure, so the comparisons with
LIGGGHTS cannot silently drop out of a green run.
"""
from __future__ import annotations

import os

import pytest

from contactnet.engines.liggghts import INSTALL_HINT, find_liggghts

REQUIRE_ENV = "CONTACTNET_REQUIRE_LIGGGHTS"


def pytest_collection_modifyitems(config, items):
    if find_liggghts() is not None:
        return
    skip = pytest.mark.skip(reason=f"LIGGGHTS is not installed: {INSTALL_HINT}")
    for item in items:
        if "liggghts" in item.keywords:
            item.add_marker(skip)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.skipped and "liggghts" in item.keywords and os.environ.get(REQUIRE_ENV) == "1":
        reason = report.longrepr[-1] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = (f"a test marked `liggghts` was skipped while {REQUIRE_ENV}=1 "
                           f"(CI must run every LIGGGHTS test): {reason}")
