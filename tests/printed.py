"""Compare a computed matrix with a matrix as the thesis prints it, digit by digit."""
from __future__ import annotations

from decimal import Decimal

import numpy as np


def parse_printed(text: str) -> list[list[str]]:
    return [row.split() for row in text.strip().splitlines()]


def assert_printed(K, text: str, skip=()):
    """Each entry of K is within half a unit of the last printed digit of the thesis's entry
    (the printed number is the rounding of the true value; at an exact tie, 110.5 printed as 111,
    either rounding is accepted).

    ``skip`` lists (row, col) entries to leave out (checked elsewhere, e.g. known misprints).
    """
    printed = parse_printed(text)
    K = np.asarray(K)
    assert K.shape == (len(printed), len(printed[0]))
    bad = []
    for i, row in enumerate(printed):
        for j, s in enumerate(row):
            if (i, j) in skip:
                continue
            decimals = max(0, -Decimal(s).as_tuple().exponent)
            half = 0.5 * 10 ** (-decimals)
            if abs(float(K[i, j]) - float(s)) > half * (1 + 1e-9):
                bad.append(f"K[{i},{j}] = {K[i, j]:.6g} is not {s} to the printed digits")
    assert not bad, "\n".join(bad)
