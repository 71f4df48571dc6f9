"""What the thesis prints (pm2e_pin.studies.published): the precision of a printed number, the
rounding comparison at half a unit of the last digit, and every printed matrix shaped as the
package's K for its model, pose and options."""
from __future__ import annotations

import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.studies.published import MATRICES, agrees, finest_decimals, parse_printed, printed_decimals


@pytest.mark.parametrize("text, decimals", [("0.18", 2), ("1.9e2", -1), ("212", 0), ("-0.0426", 4), ("3.0", 1)])
def test_printed_decimals(text, decimals):
    assert printed_decimals(text) == decimals


@pytest.mark.parametrize("text", ["0.18", "212", "-0.0426", "1.9e2", "5.3001"])
def test_a_value_agrees_within_half_a_unit_of_the_last_printed_digit(text):
    unit = 10.0 ** -printed_decimals(text)
    x = float(text)
    assert agrees(x + 0.499 * unit, text) and agrees(x - 0.499 * unit, text)
    assert not agrees(x + 0.501 * unit, text) and not agrees(x - 0.501 * unit, text)


def test_a_printed_zero_is_read_to_the_matrix_precision():
    rows = parse_printed("1.25 0\n0 12.5")
    assert rows == [["1.25", "0"], ["0", "12.5"]] and finest_decimals(rows) == 2
    assert agrees(0.4, "0") and not agrees(0.4, "0", zero_decimals=2) and agrees(0.004, "0", zero_decimals=2)


@pytest.mark.parametrize("m", MATRICES, ids=lambda m: m.item)
def test_every_printed_matrix_has_the_shape_of_the_packages_K(m):
    rows = m.rows
    mech = pm2e_pin.load_mechanism(model_path(m.model))
    n = len(pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, m.pose), "none", structural=False).axes)
    assert len(rows) == n and all(len(r) == n for r in rows), m.item
    assert all(isinstance(float(t), float) for r in rows for t in r)  # every entry a number
    assert all(0 <= r < n and 0 <= c < n for r, c in m.misprints)
