"""Shared test set-up: the `liggghts` marker skips a test where the binary cannot be found.

The binary is looked up the way the runner does (engines.liggghts.find_liggghts: the
CONTACTNET_LIGGGHTS variable, else `liggghts` on PATH), so a test skips exactly when a run
would fail for want of LIGGGHTS, and runs against the binary a user points us to.
"""
from __future__ import annotations

import pytest

from contactnet.engines.liggghts import INSTALL_HINT, find_liggghts


def pytest_collection_modifyitems(config, items):
    if find_liggghts() is not None:
        return
    skip = pytest.mark.skip(reason=f"LIGGGHTS is not installed: {INSTALL_HINT}")
    for item in items:
        if "liggghts" in item.keywords:
            item.add_marker(skip)
