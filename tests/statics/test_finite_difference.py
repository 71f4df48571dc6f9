"""``exact`` against central finite differences of the assembled equilibrium wrench."""
from __future__ import annotations

import numpy as np
import pytest
from support import MECH_I_POSES

import pm2e_pin
from pm2e_pin.model.poses import Pose, displaced
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.finite_difference import stiffness_fd


def assert_fd_agrees(mech, cfg, rtol=1e-6):
    K = stiffness(mech, cfg, "exact").K.values
    K_fd = stiffness_fd(mech, cfg).values
    err = np.abs(K - K_fd).max() / np.abs(K).max()
    assert err < rtol, f"relative error {err:.2e}"


@pytest.mark.parametrize("pose", MECH_I_POSES)
def test_exact_equals_finite_differences_mechanism_I_table_3_1(mech_I, pose):
    assert_fd_agrees(mech_I, pm2e_pin.assemble(mech_I, pose))


def random_reachable(mech, home: str, n: int, rot: float, trans: float, seed: int):
    """n configurations at random poses around ``home`` (uniform in a box of twists)."""
    rng = np.random.default_rng(seed)
    base = pm2e_pin.assemble(mech, home)
    rows = [2, 3, 4] if mech.planar else list(range(6))
    out, tries = [], 0
    while len(out) < n:
        tries += 1
        assert tries < 5 * n, "too few reachable random poses"
        twist = np.zeros(6)
        for k in rows:
            twist[k] = rng.uniform(-1, 1) * (rot if k < 3 else trans)
        pose = Pose({"ee": displaced(base.ee["ee"], twist, base.reference_point("ee"))})
        try:
            out.append(pm2e_pin.assemble(mech, pose, start=base))
        except (pm2e_pin.PoseError, pm2e_pin.SingularityError):
            continue
    return out


def test_exact_equals_finite_differences_mechanism_I_50_random_poses(mech_I):
    for cfg in random_reachable(mech_I, "I-a", 50, rot=0.6, trans=0.04, seed=1):
        assert_fd_agrees(mech_I, cfg)


def test_exact_equals_finite_differences_6ups_50_random_poses(gd_6ups):
    for cfg in random_reachable(gd_6ups, "GD", 50, rot=0.3, trans=0.03, seed=2):
        assert_fd_agrees(gd_6ups, cfg)


def test_exact_equals_finite_differences_griffis_duffy_3rpr(gd_3rpr):
    assert_fd_agrees(gd_3rpr, pm2e_pin.assemble(gd_3rpr, "GD"))


def test_thesis_differs_from_finite_differences_where_loaded(mech_I):
    """The thesis's term is not the derivative of the equilibrium wrench (DESIGN.md)."""
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    K_fd = stiffness_fd(mech_I, cfg)
    K_thesis = stiffness(mech_I, cfg, "thesis").K
    assert round(K_fd["rz", "rz"], 4) == 0.7997 and round(K_thesis["rz", "rz"], 4) == 0.1755


def test_a_mechanism_that_is_not_legs_has_the_differences_of_its_equilibria():
    """The five-bar written as a tree (its loop closed between two moving links): the differences reach every
    pose ``stiffness`` reaches, named or by the motors, and equal ``exact`` (measured: 5e-10 of max |K| at most)."""
    from conftest import ROOT

    mech = pm2e_pin.load_mechanism(ROOT / "tests" / "model" / "general" / "five_bar_tree.urdf")
    assert not mech.has_legs
    cfgs = [pm2e_pin.assemble(mech, p) for p in mech.poses]
    cfgs.append(pm2e_pin.assemble(mech, Pose({}, None, {"leg1_motor": 0.4, "leg2_motor": 2.8})))
    for cfg in cfgs:
        K = stiffness(mech, cfg, "exact").K
        fd = stiffness_fd(mech, cfg)
        on = [fd.rows.index(a) for a in K.rows]  # the end-effector's declared directions, x y
        assert K.rows == ("x", "y") and np.abs(fd.values[np.ix_(on, on)] - K.values).max() < 1e-8 * np.abs(
            K.values).max(), cfg.label
