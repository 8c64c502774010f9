"""Which text may reach a LIGGGHTS deck: one definition for the case reader (which refuses a bad
case file with its line) and the deck renderer (which refuses to emit a bad value whatever its origin).

LIGGGHTS reads a deck with LAMMPS's parser (input.cpp), one line per command:
- a newline ends a command, so a name "x\\nshell touch f" would run a shell command; any other
  control character (carriage return, tab, NUL, Unicode line separators) has no business in a
  label either and is refused with it;
- a line whose last printable character is `&` swallows the next line (measured with the
  Debian 3.8.0 binary: a comment line ending in `&` hides the command after it);
- outside quotes `#` starts a comment (it would cut the rest of a command), `$x` and `${x}`
  expand variables, and quotes group or end arguments.
Inside a comment only the first two matter: `$`, `#` and quotes there are not read (checked
with the same binary), so a description may say "Kobylka & Molenda's cuboid".
"""

from __future__ import annotations

import unicodedata

# characters that change what a command line means when they appear in an argument
COMMAND_SPECIAL = ("$", "&", "#", '"', "'")
LINE_CONTINUATION = "&"


def control_characters(text: str) -> list[str]:
    """The control characters of `text` (Unicode categories Cc, Cf, Zl, Zp), each as its repr."""
    found = []
    for ch in text:
        if unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") and repr(ch) not in found:
            found.append(repr(ch))
    return found


def comment_problem(text: str) -> str | None:
    """Why `text` cannot stand in a deck comment (None when it can)."""
    bad = control_characters(text)
    if bad:
        return (f"it contains the control character(s) {', '.join(bad)}: a newline would end the comment "
                "and let the rest be read as LIGGGHTS commands")
    if text.rstrip().endswith(LINE_CONTINUATION):
        return "it ends with '&', which LIGGGHTS reads as a line continuation that swallows the next command"
    return None


def argument_problem(text: str) -> str | None:
    """Why `text` cannot stand as a word of a deck command (None when it can)."""
    problem = comment_problem(text)
    if problem:
        return problem
    special = [c for c in COMMAND_SPECIAL if c in text]
    if special:
        return (f"it contains {' '.join(special)}, which LIGGGHTS reads as a variable, a line continuation, "
                "a comment or a quote")
    return None
