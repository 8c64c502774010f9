"""The reader errors and fixes that every dump format shares."""

from __future__ import annotations

from contactnet.errors import ContactnetError

FIX_TRUNCATED = ("the run was probably killed while writing; pass skip_incomplete=True "
                 "(--skip-incomplete) to drop an incomplete last frame, or rerun")
FIX_CORRUPT = "the file is damaged or not a LAMMPS/LIGGGHTS text dump; regenerate it"
FIX_IDS = ("add `dump_modify <dump-ID> format ...` with %d for the id columns "
           "(LIGGGHTS prints %g, which rounds ids of 1e6 and more), or keep ids below 1e6")


class TruncatedFrame(ContactnetError):
    """A frame with fewer rows (or header lines) than announced.

    at_end is True when the file ends inside the frame: the state a killed run leaves, which
    skip_incomplete may skip. A truncated frame followed by another frame is never skipped.
    """

    def __init__(self, what: str, where: str, *, at_end: bool, fix: str = FIX_TRUNCATED):
        super().__init__(what, where, fix)
        self.at_end = at_end
