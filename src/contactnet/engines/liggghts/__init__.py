"""The LIGGGHTS engine: deck rendering (deck.py; the templates stay in the top-level
liggghts_templates/ and are installed into the wheel), meshes for insertion faces (meshes.py),
and the runner that launches the binary and watches it (runner.py)."""

from contactnet.engines.liggghts.runner import INSTALL_HINT, find_liggghts, require_liggghts, run

__all__ = ["INSTALL_HINT", "find_liggghts", "require_liggghts", "run"]
