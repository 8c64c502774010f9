"""Studies: what accuracy costs in time. A grid of settings (grid.py) runs as points
(runner.py): full packings or a single-collision probe (collision.py) on scenes (scenes.py),
judged by metrics (metrics.py) and written as a table, figures and a report (report.py)."""
