"""Compare a computed matrix with a matrix as the thesis prints it, digit by digit."""
from __future__ import annotations

from decimal import Decimal

import numpy as np


def parse_printed(text: str) -> list[list[str]]:
    return [row.split() for row in text.strip().splitlines()]


def assert_printed(K, text: str, skip=()):
    """Each entry of K, rounded to as many decimals as the printed entry, equals it.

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
            value = round(float(K[i, j]), decimals)
            if value == 0.0:
                value = 0.0  # -0.0 prints as 0
            if abs(value - float(s)) > 10 ** (-decimals) * 1e-6:
                bad.append(f"K[{i},{j}] = {K[i, j]:.6g} prints as {value:.{decimals}f}, thesis {s}")
    assert not bad, "\n".join(bad)
