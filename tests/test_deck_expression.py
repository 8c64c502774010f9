"""The `expression` filter of the deck: the settle criterion's formulas (written by physics)
reach a deck only when they are made of formula words, so that even a physics-side bug cannot
add a command, expand a variable or continue a line."""

from __future__ import annotations

import pytest

from contactnet.engines.liggghts.deck_values import DeckValueError, expression


@pytest.mark.parametrize("formula", ["v_inserted >= 300 && v_vmax < 0.01",
                                     "(v_quiet_checks >= 4) || step >= 1e+06",
                                     "v_ke_per_particle < 1.5e-12 && c_vmax*2 <= 0.3"])
def test_formulas_pass(formula):
    assert expression(formula) == formula


@pytest.mark.parametrize("formula", ["v_a > 1 & v_b",            # a lone & continues the line
                                     "${vmax} > 1",                # immediate expansion
                                     "v_a > 1 # comment",
                                     'v_a > 1" shell touch x "',
                                     "v_a > 1\nshell touch x",
                                     "v_a > 1;"])
def test_anything_else_is_refused(formula):
    with pytest.raises(DeckValueError):
        expression(formula)
