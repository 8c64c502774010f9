"""Studies: what accuracy costs in time. A grid of settings (grid.py) runs as points
(runner.py): full packings or a single-collision probe (collision.py) on scenes (scenes.py),
judged by metrics (metrics.py) and written as a table, figures and a report (report.py)."""

import sys as _sys
import types as _types


class _CallableStudyPackage(_types.ModuleType):
    """The package is also the API's `contactnet.study(...)`: once imported, the package is the
    attribute `contactnet.study`, so calling it must run a study (study.entry.study_case)."""

    def __call__(self, *args, **kwargs):
        from contactnet.study.entry import study_case

        return study_case(*args, **kwargs)


_sys.modules[__name__].__class__ = _CallableStudyPackage
