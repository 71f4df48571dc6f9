"""Results keep joint values and placements, not a Pinocchio ``Data`` per pose (megabytes each for a
large model): every analysis's configuration is detached, and any analysis takes it back."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.compliance import compliance
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.options import AnalysisOptions


@pytest.mark.parametrize("loading", ["thesis", "none", "exact"])
def test_a_stiffness_result_keeps_no_data_and_its_configuration_analyses_again(mech_IV, loading):
    cfg = pm2e_pin.assemble(mech_IV, mech_IV.home_pose)
    res = stiffness(mech_IV, cfg, loading)
    assert res.configuration.data is None and cfg.data is not None  # the user's configuration is left as it was
    again = stiffness(mech_IV, res.configuration, loading).K.values
    assert np.abs(again - res.K.values).max() <= 1e-9 * np.abs(res.K.values).max()


def test_compliance_and_deflection_results_keep_no_data(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    assert compliance(mech_I, cfg, AnalysisOptions(loading="exact")).configuration.data is None
    d = pm2e_pin.deflect(mech_I, cfg, Loads({"ee": np.array([0.0, 0.0, 0.01, 1.0, 0.0, 0.0])}), steps=2)
    assert d.configuration.data is None and d.start.data is None
    assert d.stiffness.configuration.data is None
