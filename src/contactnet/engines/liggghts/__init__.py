"""The LIGGGHTS engine: deck rendering (deck.py; the templates stay in the top-level
liggghts_templates/ and are installed into the wheel), meshes for insertion faces (meshes.py),
the binary and its version (binary.py), the reading of its output (log_scan.py), and the
engine that launches and watches it (runner.py)."""

from contactnet.engines.liggghts.binary import INSTALL_HINT, find_liggghts, liggghts_version, require_liggghts

__all__ = ["INSTALL_HINT", "LiggghtsEngine", "find_liggghts", "liggghts_command", "liggghts_version",
           "require_liggghts", "run"]


def __getattr__(name: str):
    # the runner (and through the deck, jinja2) only when asked for: finding the binary is light
    if name in ("LiggghtsEngine", "liggghts_command", "run"):
        from contactnet.engines.liggghts import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'contactnet.engines.liggghts' has no attribute {name!r}")
