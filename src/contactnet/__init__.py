"""contactnet: LIGGGHTS driver and contact-network analysis after Kobylka & Molenda (2013).

The Python API (contactnet.api) in a few names:

- `load_case(path_or_name)`: a validated Case from a case file or a shipped case;
  `Case.replace({...}, seed=...)` changes keys and validates again;
- `run(case, out, engine="auto")`: a Run (folder and run record);
- `analyze(run_or_paths)`: an Analysis with its maps, pandas tables and figures;
- `study(case, vary, out)`: what accuracy costs, as `contactnet study` measures it.

These names are loaded on first use (a module `__getattr__`), so `import contactnet` and the
command line's `--help` do not pay for numpy, pandas, scipy, numba or matplotlib.
"""

from __future__ import annotations

__version__ = "0.1.0"

# name -> the module it comes from; `study` is the contactnet.study package itself, which is
# callable (a submodule import makes the package the attribute, so it has to be the function too)
_LAZY = {"load_case": "contactnet.api", "run": "contactnet.api", "analyze": "contactnet.api",
         "Analysis": "contactnet.api", "Run": "contactnet.api", "StudyOutcome": "contactnet.api",
         "Case": "contactnet.case", "ContactnetError": "contactnet.errors", "study": None}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    import importlib

    if name not in _LAZY:
        raise AttributeError(f"module 'contactnet' has no attribute {name!r}")
    if _LAZY[name] is None:
        return importlib.import_module(f"contactnet.{name}")
    return getattr(importlib.import_module(_LAZY[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
