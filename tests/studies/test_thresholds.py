"""Eqs. 3.24-3.25 (6.31-6.32) by hand."""
from __future__ import annotations

import numpy as np
import pytest

from pm2e_pin.labelled import LabelledMatrix
from pm2e_pin.studies.published import RESOLUTIONS
from pm2e_pin.studies.thresholds import minimum_diagonal, thresholds


def test_thresholds_by_hand():
    dm, df = thresholds(0.2, 100.0, RESOLUTIONS)
    assert dm == pytest.approx(0.2 / 80 + 2 / 4000) and df == pytest.approx(100 / 2000 + 2 / 100)
    # a negative or missing minimum cannot lower the sensor's own part
    assert thresholds(-0.3, None, RESOLUTIONS) == (pytest.approx(2 / 4000), pytest.approx(2 / 100))


def test_minimum_diagonal_says_where():
    axes = ("e1.rz", "e1.x", "e1.y")
    a = LabelledMatrix(np.diag([0.5, 300.0, 250.0]), axes, axes)
    b = LabelledMatrix(np.diag([0.4, 280.0, 260.0]) + 7.0, axes, axes)  # off-diagonal entries play no part
    low = minimum_diagonal([("P1", a), ("P2", b)])
    assert (low.k_phi, low.k_p) == (0.5, 250.0) and (low.where_phi, low.where_p) == ("P1 e1.rz", "P1 e1.y")
    only_forces = minimum_diagonal([("P", LabelledMatrix(np.eye(2), ("x", "y"), ("x", "y")))])
    assert only_forces.k_phi is None and only_forces.k_p == 1.0
