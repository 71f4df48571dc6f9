"""model/builder.py: a model written from Python (what scripts/generate_models.py does for every bundled
model; tests/model/test_file_format.py checks those files are its output) reads back as written: a
planar RPR leg with a spring, a loop, an end-effector and a pose, assembled and analysed."""
from __future__ import annotations

import numpy as np
import pytest
from lxml import etree

import pm2e_pin
from pm2e_pin.model.builder import ModelBuilder
from pm2e_pin.model.extension import NS


def one_leg(name="one & <leg>"):
    """A 1-DoF planar slider: base -> prismatic spring along x -> tip, welded (planar) to the end-effector
    body, which a floating joint carries."""
    b = ModelBuilder(name, planar=True, description='a "quoted" description', home="p0")
    b.comment("written by test_builder")
    b.link("base")
    b.joint("slide", "prismatic", "base", "tip", axis=(1, 0, 0), limits=(0.0, 1.0), role="passive_compliant",
            stiffness=250.0, rest=0.2, seed=0.3)
    b.floating("ee_free", "base", "ee")
    b.loop("leg", "tip", "ee", kind="planar")
    b.end_effector("ee", "ee")
    b.pose("p0", {"ee": ((0.3, 0.0, 0.0), (0.0, 0.0, 0.0))})
    return b


def test_written_model_reads_back(tmp_path):
    path = tmp_path / "one.urdf"
    one_leg().write(path)
    root = etree.parse(str(path)).getroot()
    assert root.get("name") == "one & <leg>"  # quoted as XML
    assert root.find(f"{{{NS}}}mechanism").get("description") == 'a "quoted" description'
    mech = pm2e_pin.load_mechanism(path)
    assert mech.planar and list(mech.poses) == ["p0"] and mech.home_pose == "p0"
    (j,) = mech.joints
    assert (j.name, j.kind, j.role.role, j.role.stiffness, j.role.rest, j.role.seed) == (
        "slide", "prismatic", "passive_compliant", 250.0, 0.2, 0.3)
    assert mech.limits(j.joint_id) == (0.0, 1.0)
    assert [(c.name, c.kind) for c in mech.closures] == [("leg", "planar")]


def test_written_model_is_analysed(tmp_path):
    """Moving the end-effector along x by the pose slides the spring: q = 0.3 m, tau = -k (q - rest) = -25 N,
    and K_xx = k (the slider is the only thing that resists x)."""
    path = tmp_path / "one.urdf"
    one_leg("one").write(path)
    mech = pm2e_pin.load_mechanism(path)
    cfg = pm2e_pin.assemble(mech, "p0")
    assert cfg.q[mech.joint("slide").idx_q] == pytest.approx(0.3, abs=1e-12)
    res = pm2e_pin.stiffness(mech, cfg, loading="none", structural=False)
    assert res.K["x", "x"] == pytest.approx(250.0, rel=1e-12)
    assert res.wrench["x"] == pytest.approx(-250.0 * (0.3 - 0.2), rel=1e-12)
    assert np.isfinite(res.K.values).all()
