"""Whether the compiled parsers (fastparse, numba) are used, and the module when they are.

USE_FASTPARSE False (no numba) makes the text readers fall back to pandas and numpy, as tests
do to cover that path. fastparse is imported at the first parse, so importing the package does
not import numba (~0.7 s).
"""

from __future__ import annotations

import functools
import importlib.util

USE_FASTPARSE = importlib.util.find_spec("numba") is not None


@functools.cache
def _module():
    from contactnet.io import fastparse
    return fastparse if fastparse.AVAILABLE else None


def fastparse_module():
    """The fastparse module when it is to be used (USE_FASTPARSE, read at each call, and numba
    importable), else None."""
    return _module() if USE_FASTPARSE else None
