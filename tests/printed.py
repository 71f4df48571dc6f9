"""Compare a computed matrix with a matrix as the thesis prints it, digit by digit (the printed
matrices and the rule are pm2e_pin.studies.published's, which `pm2e reproduce` uses too)."""
from __future__ import annotations

import numpy as np

from pm2e_pin.studies.published import agrees, finest_decimals, matrix, parse_printed


def assert_printed(K, text: str, skip=()):
    """Each entry of K is within half a unit of the last printed digit of the thesis's entry
    (the printed number is the rounding of the true value; at an exact tie, 110.5 printed as 111,
    either rounding is accepted); a printed 0 to the matrix's finest printed precision.

    ``skip`` lists (row, col) entries to leave out (checked elsewhere, e.g. known misprints).
    """
    printed = parse_printed(text)
    K = np.asarray(K)
    assert K.shape == (len(printed), len(printed[0]))
    zeros = finest_decimals(printed)
    bad = [f"K[{i},{j}] = {K[i, j]:.6g} is not {s} to the printed digits" for i, row in enumerate(printed)
           for j, s in enumerate(row) if (i, j) not in skip and not agrees(K[i, j], s, zeros)]
    assert not bad, "\n".join(bad)


def assert_published(K, item: str):
    """K against the published matrix ``item`` (e.g. "Eq. 3.28"); its documented misprints must
    come out as the values documented for them."""
    pm = matrix(item)
    assert_printed(K, pm.text, skip=pm.misprints)
    for (i, j), diff in pm.misprints.items():
        assert diff.holds(np.asarray(K)[i, j]), (item, i, j, float(np.asarray(K)[i, j]))
