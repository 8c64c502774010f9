"""What a LIGGGHTS deck may contain: the finalize hook every rendered value passes and the
`comment` filter (see contactnet.case.safe_text for the parser facts behind both).

The case reader already refuses a bad case file with its line; these refuse a bad value
whatever its origin (a Case built in memory by a study, a file name, an initial file's path),
so that no value can ever add a LIGGGHTS command to a deck.
"""

from __future__ import annotations

import math
import re

from contactnet.case.safe_text import argument_problem, comment_problem
from contactnet.errors import ContactnetError


class DeckValueError(ContactnetError):
    """A value that would change the commands of a deck (see contactnet.case.safe_text)."""


def refuse(value: object, problem: str) -> DeckValueError:
    """The error for a value that cannot be written into a deck, and why (render_deck adds the case)."""
    return DeckValueError(f"refusing to write {value!r} into a LIGGGHTS deck: {problem}", "the deck renderer",
                          "remove the character from the case's name, description or file name (or the "
                          "initial file's name); a case file can never add LIGGGHTS commands")


class CommentText(str):
    """Text checked for a deck comment: `$`, `#` and quotes may stay, newlines and a final `&` may not."""


def comment_text(value: object) -> CommentText:
    """`value` as text for a comment line (or a data file's title), refused when it could end the
    comment (a control character) or swallow the next line (a final `&`)."""
    text = str(value)
    problem = comment_problem(text)
    if problem:
        raise refuse(text, problem)
    return CommentText(text)


class DeckExpression(str):
    """A LIGGGHTS equal-style formula checked by `expression`: names, numbers, operators, parentheses."""


# v_name, c_name, thermo keywords, numbers (1e-3), arithmetic, comparisons and && / || only: no
# `$` (immediate expansion), `#`, quotes or a lone `&` (line continuation)
_EXPRESSION = re.compile(r"^(?:[A-Za-z0-9_.+\-*/^<>=!() ]|&&|\|\|)+$")


def expression(value: object) -> DeckExpression:
    """`value` as the formula of a `variable NAME equal "..."` line (the settle criterion's
    conditions, which physics writes): refused unless it is made of the formula's words alone."""
    text = str(value)
    if not _EXPRESSION.match(text):
        raise refuse(text, "a deck formula may hold only names, numbers, arithmetic, comparisons, "
                           "parentheses, && and ||")
    return DeckExpression(text)


def deck_value(value: object) -> str:
    """The finalize hook of the deck environment: every `{{ ... }}` a template renders passes here.

    Comment text (the `comment` filter) is already checked; anything else is a word of a command
    and must not contain a character that starts a new command, continues a line, expands a
    variable, starts a comment or closes a quote. A missing value (None) is refused too.
    """
    if isinstance(value, (CommentText, DeckExpression)):
        return value
    if value is None:
        raise refuse(value, "the value is missing (a template names something the case does not have)")
    if isinstance(value, float) and not math.isfinite(value):
        raise refuse(value, "it is not a finite number")
    text = str(value)
    problem = argument_problem(text)
    if problem:
        raise refuse(text, problem)
    return text
