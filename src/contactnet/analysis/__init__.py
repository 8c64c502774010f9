"""Analysis of a packing: contacts from a frame (contacts.py), their projection onto the (φ, θ)
plane (projection.py), statistics (stats.py), figures (plots.py), exported files (export.py),
and the pipeline that ties them together for a run folder or a set of dumps (pipeline.py)."""
