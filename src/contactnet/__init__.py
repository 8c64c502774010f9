"""contactnet: LIGGGHTS driver and contact-network analysis after Kobylka & Molenda (2013)."""

__version__ = "0.1.0"
