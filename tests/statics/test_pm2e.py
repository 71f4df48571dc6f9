"""Parallel manipulators with two end-effectors (Ch. 5, 6): Mechanisms III, IV and a made-up one."""
from __future__ import annotations

import math
import re
import sys

import numpy as np
import pytest
from conftest import ROOT, model_path
from printed import assert_published

import pm2e_pin
from pm2e_pin.model.graph import pm2e_graph
from pm2e_pin.model.poses import Pose, displaced, parse_pose_text
from pm2e_pin.statics.pm2e import differential_wrench, static_wrenches
from pm2e_pin.statics.pm2e_jacobian import leg_wrenches, pm2e_inverse_jacobian, pm2e_jacobian
from pm2e_pin.studies.published import TABLE_5_1, TABLE_6_1, TABLE_6_2


def K_of(mech, pose, loading, **kw):
    return pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, pose), loading, **kw).K


def mirror_x() -> np.ndarray:
    """x -> -x with the end-effectors swapped, on [e1.rx .. e1.z, e2.rx .. e2.z] (rotations are
    pseudo-vectors: rx stays, ry and rz flip)."""
    M = np.diag([1.0, -1.0, -1.0, -1.0, 1.0, 1.0])
    S = np.zeros((12, 12))
    S[:6, 6:] = M
    S[6:, :6] = M
    return S


# ----------------------------------------------------------------------------- topology


def test_graph_of_mechanism_III(mech_III):
    g = pm2e_graph(mech_III)
    assert (g.ee1, g.ee2) == ("ee1", "ee2")
    assert set(g.terminal_links) == {"ee1", "ee2", "n2", "n4"}
    assert {t: [c.name for c in legs] for t, legs in g.legs.items()} == \
        {"ee1": ["leg1"], "n2": ["leg2"], "ee2": ["leg3"], "n4": ["leg4"]}
    o1, o2 = g.ee_chains
    assert [(s.chain.name, s.forward) for s in o1.steps] == [("loop12", True), ("loop23", True)]
    assert [(s.chain.name, s.forward) for s in o2.steps] == [("loop41", False), ("loop34", False)]
    assert o1.intermediate_links == ["n2"] and o2.intermediate_links == ["n4"]
    assert o1.connectivity == o2.connectivity == 3


def test_graph_of_mechanism_IV_and_of_the_five_legged_pm2e(mech_IV, five):
    o1, o2 = pm2e_graph(mech_IV).ee_chains
    assert (o1.connectivity, o2.connectivity) == (3, 3) and o1.intermediate_links == ["n2"]
    assert o2.intermediate_links == []
    o1, o2 = pm2e_graph(five).ee_chains
    assert o1.intermediate_links == ["n2"] and o2.intermediate_links == ["n5", "n4"]


# ----------------------------------------------------------------------------- Mechanism III


def test_eq_6_34_mechanism_III_thesis_pose_III_a(mech_III):
    K = K_of(mech_III, "III-a", "thesis", frame="measurement")
    assert K.rows == ("e1.rz", "e1.x", "e1.y", "e2.rz", "e2.x", "e2.y")
    assert_published(K.values, "Eq. 6.34")


def test_eq_6_35_mechanism_III_unloaded_pose_III_a(mech_III):
    K = K_of(mech_III, "III-a", "none", frame="measurement")
    assert_published(K.values, "Eq. 6.35")


def test_sect_6_4_1_minimum_translational_stiffness_and_threshold(mech_III):
    """k_p,min = 2.5e2 over Table 6.1 and the threshold 0.145 N of Eq. 6.32."""
    k_p = min(min(np.diag(K_of(mech_III, p, "thesis", frame="measurement").values)[[1, 2, 4, 5]])
              for p in TABLE_6_1)
    assert round(k_p, -1) == 250
    assert round(k_p / 2000 + 2 / 100, 3) == 0.145


@pytest.mark.parametrize("pose", TABLE_6_1)
def test_mechanism_III_exact_equals_finite_differences(mech_III, pose):
    cfg = pm2e_pin.assemble(mech_III, pose)
    K = pm2e_pin.stiffness(mech_III, cfg, "exact").K.values
    assert np.abs(K - pm2e_pin.stiffness_fd(mech_III, cfg).values).max() < 1e-6 * np.abs(K).max()


def test_mechanism_III_exact_equals_finite_differences_at_30_random_poses(mech_III):
    rng = np.random.default_rng(5)
    base = pm2e_pin.assemble(mech_III, "III-a")
    done = 0
    for _ in range(90):
        placements = {}
        for ee in ("ee1", "ee2"):
            twist = np.zeros(6)
            twist[2], twist[3], twist[4] = rng.uniform(-0.3, 0.3), *rng.uniform(-0.015, 0.015, 2)
            placements[ee] = displaced(base.ee[ee], twist, base.reference_point(ee))
        try:
            cfg = pm2e_pin.assemble(mech_III, Pose(placements), start=base)
        except (pm2e_pin.PoseError, pm2e_pin.SingularityError):
            continue
        K = pm2e_pin.stiffness(mech_III, cfg, "exact").K.values
        assert np.abs(K - pm2e_pin.stiffness_fd(mech_III, cfg).values).max() < 1e-6 * np.abs(K).max()
        done += 1
        if done == 30:
            break
    assert done == 30


def test_mechanism_III_exact_has_no_rotational_stiffness_and_is_symmetric(mech_III):
    """No moment reaches an end-effector (revolutes at p_e): the exact K has zero rotational rows
    and columns; the thesis's 6.34 has rotational entries for EE1 only (THESIS-NOTES)."""
    exact = K_of(mech_III, "III-a", "exact", frame="measurement")
    scale = np.abs(exact.values).max()
    for axis in ("e1.rz", "e2.rz"):
        i = exact.rows.index(axis)
        assert np.abs(exact.values[i]).max() < 1e-9 * scale and np.abs(exact.values[:, i]).max() < 1e-9 * scale
    assert np.allclose(exact.values, exact.values.T, atol=1e-9 * scale)
    thesis = K_of(mech_III, "III-a", "thesis", frame="measurement")
    assert abs(thesis["e1.rz", "e1.rz"]) > 0.5 and np.abs(thesis.values[3]).max() < 1e-9 * scale


def test_mechanism_III_exact_against_thesis_figures(mech_III):
    """THESIS-NOTES: at III-a exact xx 398.4, x1x2 -117.5, yy 295.7, y1y2 -0.7 against the thesis's
    365.6, -84.7, 254.7, 40.3: the exact K is stiffer, as the thesis's measurements were."""
    exact, thesis = K_of(mech_III, "III-a", "exact"), K_of(mech_III, "III-a", "thesis")
    pairs = {("e1.x", "e1.x"): (398.4, 365.6), ("e1.x", "e2.x"): (-117.5, -84.7), ("e1.y", "e1.y"): (295.7, 254.7),
             ("e1.y", "e2.y"): (-0.7, 40.3)}
    for key, (e, t) in pairs.items():
        assert round(exact[key], 1) == e and round(thesis[key], 1) == t


# ----------------------------------------------------------------------------- Mechanism IV


def test_mechanism_IV_wrenches_near_zero_at_a0(mech_IV):
    """The mechanism was zeroed at a0 (Sect. 5.6.2): legs 1 and 3 are torque-free there (leg 2's
    flexure nearly so), so its wrenches are a few per cent of those elsewhere in Table 5.1."""
    def parts(pose):
        W = static_wrenches(mech_IV, pm2e_pin.assemble(mech_IV, pose), "measurement")
        return (max(abs(W[f"e{i}.{a}"]) for i in (1, 2) for a in "xyz"),
                max(abs(W[f"e{i}.{a}"]) for i in (1, 2) for a in ("rx", "ry", "rz")))
    f0, m0 = parts("a0")
    f_max = max(parts(p)[0] for p in TABLE_5_1 if p != "a0")
    m_max = max(parts(p)[1] for p in TABLE_5_1 if p != "a0")
    assert f0 < 0.02 and f0 < 0.03 * f_max
    assert m0 < 0.03 * m_max


@pytest.mark.parametrize("pose", TABLE_5_1)
def test_mechanism_IV_end_effector_wrenches_sum_to_the_leg_wrenches(mech_IV, pose):
    cfg = pm2e_pin.assemble(mech_IV, pose)
    W = static_wrenches(mech_IV, cfg, "world").values
    legs = sum(leg_wrenches(cfg, pm2e_jacobian(mech_IV, cfg)).values())
    assert np.allclose(W[:6] + W[6:], legs, atol=1e-12)


@pytest.mark.parametrize("pose", ["IV-a", "b1", "c2", "f1"])
def test_mechanism_IV_mirror_symmetry_of_wrenches_and_K(mech_IV, pose):
    cfg = pm2e_pin.assemble(mech_IV, pose)
    S = mirror_x()
    for frame in ("measurement", "world"):
        W = static_wrenches(mech_IV, cfg, frame).values
        assert np.abs(S @ W - W).max() < 1e-9 * max(1.0, np.abs(W).max())
        for loading in ("none", "exact"):
            K = pm2e_pin.stiffness(mech_IV, cfg, loading, frame=frame).K.values
            assert np.abs(S @ K @ S - K).max() < 1e-9 * np.abs(K).max(), (loading, frame)


def test_mechanism_IV_thesis_loading_breaks_the_mirror_symmetry_slightly(mech_IV):
    """The thesis anchors the end-effector serial chains at EE2 (as 6.34's EE1-only rotational
    entries show for Mechanism III): an asymmetry max|S K S - K| / max|K| (measurement frames)
    of 0.05 % at pose a0 up to 3.4 % at pose e0 over Table 5.1; docs/pm2e.md states the same."""
    S = mirror_x()
    errors = {}
    for pose in TABLE_5_1:
        K = K_of(mech_IV, pose, "thesis", frame="measurement").values
        errors[pose] = np.abs(S @ K @ S - K).max() / np.abs(K).max()
    worst, least = max(errors, key=errors.get), min(errors, key=errors.get)
    assert (worst, round(100 * errors[worst], 1)) == ("e0", 3.4)
    assert (least, round(100 * errors[least], 2)) == ("a0", 0.05)
    doc = " ".join((ROOT / "docs" / "pm2e.md").read_text().split())
    assert "ranges from 0.05 % (pose a0) to 3.4 % (pose e0) over Table 5.1" in doc


def test_mechanism_IV_K_at_IV_a(mech_IV):
    """12x12, unloaded part symmetric, symmetric part positive definite, and the strong negative
    z1-z2 coupling of Sect. 6.5 (a relative motion along Z is constrained)."""
    res = pm2e_pin.stiffness(mech_IV, pm2e_pin.assemble(mech_IV, "IV-a"), "thesis", frame="measurement")
    K = res.K
    assert K.values.shape == (12, 12) and K.rows[0] == "e1.rx" and K.rows[-1] == "e2.z"
    E = res.elastic_part.values
    assert np.allclose(E, E.T, atol=1e-10 * np.abs(E).max())
    assert np.linalg.eigvalsh((K.values + K.values.T) / 2).min() > 0
    assert K["e1.z", "e2.z"] < -0.5 * K["e1.z", "e1.z"]


def test_mechanism_IV_minimum_diagonal_over_table_6_2(mech_IV):
    """Sect. 6.4.2: k_phi,min = 1.04 and k_p,min = 60 (THESIS-NOTES: the post l_3 = 42.5 mm gives
    values near them, about 44 mm fits slightly better)."""
    diags = [np.diag(K_of(mech_IV, p, "thesis", frame="measurement").values) for p in TABLE_6_2]
    k_phi = min(min(d[[0, 1, 2, 6, 7, 8]]) for d in diags)
    k_p = min(min(d[[3, 4, 5, 9, 10, 11]]) for d in diags)
    assert abs(k_phi / 1.04 - 1) < 0.03 and abs(k_p / 60 - 1) < 0.03


def test_mechanism_IV_exact_equals_finite_differences_along_its_degrees_of_freedom(mech_IV):
    """Along the two DoFs (gripping in x, a common z motion) the mechanism moves without
    deforming, so the rigid re-assembly checks the exact K (without structural compliance,
    which the rigid re-assembly does not see)."""
    cfg = pm2e_pin.assemble(mech_IV, "b1")
    K = pm2e_pin.stiffness(mech_IV, cfg, "exact", structural=False).K.values
    for d in (np.r_[0, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, 0], np.r_[0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 1]):
        d = d / np.linalg.norm(d)
        sides = []
        for h in (1e-6, -1e-6):
            placements = {ee: displaced(cfg.ee[ee], d[6 * i:6 * i + 6] * h, cfg.reference_point(ee))
                          for i, ee in enumerate(("ee1", "ee2"))}
            moved = pm2e_pin.assemble(mech_IV, Pose(placements), start=cfg, reference=cfg.reference_local)
            sides.append(static_wrenches(mech_IV, moved, "ee").values)
        fd = -(sides[0] - sides[1]) / 2e-6
        assert np.abs(K @ d - fd).max() < 1e-6 * np.abs(K).max()


def _generated(name, tmp_path, **kw):
    sys.path.insert(0, str(ROOT / "scripts"))
    import generate_models
    path = tmp_path / f"{name}.urdf"
    getattr(generate_models, name)(**kw).write(path)
    return pm2e_pin.load_mechanism(path)


def test_exact_K_does_not_depend_on_which_loop_link_carries_the_post(mech_IV, tmp_path):
    """Leg 2's post part of the loop link towards EE2 or towards EE1: the same mechanism, the
    same exact and unloaded K (the thesis's term depends on the choice)."""
    other = _generated("mechanism_IV", tmp_path, vertex_link="ee1")
    for loading in ("none", "exact"):
        a, b = K_of(mech_IV, "b1", loading).values, K_of(other, "b1", loading).values
        assert np.abs(a - b).max() < 1e-9 * np.abs(a).max(), loading
    a, b = K_of(mech_IV, "b1", "thesis").values, K_of(other, "b1", "thesis").values
    assert np.abs(a - b).max() > 1e-4 * np.abs(a).max()


def test_exact_K_does_not_depend_on_the_order_of_the_end_effectors(mech_IV, tmp_path):
    src = model_path("mechanism_IV.urdf").read_text()
    blocks = re.findall(r'  <pm2e:end_effector name="ee\d".*?</pm2e:end_effector>\n', src, re.S)
    swapped = src.replace(blocks[0] + blocks[1], blocks[1] + blocks[0])
    f = tmp_path / "swapped.urdf"
    f.write_text(swapped)
    other = pm2e_pin.load_mechanism(f)
    assert list(other.end_effectors) == ["ee2", "ee1"]
    P = np.zeros((12, 12))
    P[:6, 6:] = P[6:, :6] = np.eye(6)
    for loading in ("none", "exact"):
        a, b = K_of(mech_IV, "c1", loading).values, K_of(other, "c1", loading).values
        assert np.abs(P @ b @ P - a).max() < 1e-9 * np.abs(a).max(), loading


def test_measurement_frames_sit_42_6_mm_above_the_end_effectors(mech_IV):
    cfg = pm2e_pin.assemble(mech_IV, "IV-b")
    W_ee, W_m = static_wrenches(mech_IV, cfg, "ee"), static_wrenches(mech_IV, cfg, "measurement")
    # the same forces; the moment about the higher point differs by r x f with r = -h_s e3
    for i in (1, 2):
        f = np.array([W_ee[f"e{i}.{a}"] for a in "xyz"])
        m_ee = np.array([W_ee[f"e{i}.{a}"] for a in ("rx", "ry", "rz")])
        m_m = np.array([W_m[f"e{i}.{a}"] for a in ("rx", "ry", "rz")])
        assert np.allclose(m_m, m_ee - np.cross([0, 0, 0.0426], f), atol=1e-12)


def test_differential_wrench_eq_6_29(mech_IV):
    """The change of the wrenches between two poses, in the frames before the displacement; in
    fixed frames the plain difference, and -K dx for a small displacement along a DoF."""
    a0, a1 = pm2e_pin.assemble(mech_IV, "a0"), pm2e_pin.assemble(mech_IV, "a1")
    dW = differential_wrench(mech_IV, a0, a1, "world").values
    assert np.allclose(dW, static_wrenches(mech_IV, a1, "world").values - static_wrenches(mech_IV, a0, "world").values,
                       atol=1e-12)
    dWm = differential_wrench(mech_IV, a0, a1, "measurement")
    assert np.isclose(dWm["e1.x"], dW[3]) and np.isclose(dWm["e2.z"], dW[11])  # forces do not depend on the point
    h = 1e-6
    placements = {ee: displaced(a0.ee[ee], np.r_[0, 0, 0, s * h, 0, 0], a0.reference_point(ee))
                  for ee, s in (("ee1", -1), ("ee2", 1))}
    small = pm2e_pin.assemble(mech_IV, Pose(placements), start=a0, reference=a0.reference_local)
    K = pm2e_pin.stiffness(mech_IV, a0, "exact", structural=False).K.values
    dx = np.r_[0, 0, 0, -h, 0, 0, 0, 0, 0, h, 0, 0]
    # Eq. 6.29 holds the frames of a0 fixed in space; the exact K moves the reference points with
    # the end-effectors: the two differ by the moment of the force about the moved point.
    W0 = static_wrenches(mech_IV, a0, "ee").values
    arm = np.zeros(12)
    for i in (0, 1):
        arm[6 * i:6 * i + 3] = np.cross(dx[6 * i + 3:6 * i + 6], W0[6 * i + 3:6 * i + 6])
    dW = differential_wrench(mech_IV, a0, small, "ee").values
    assert np.abs(dW - (-K @ dx + arm)).max() < 1e-4 * np.abs(dW).max()  # second order in h


def test_inverse_jacobian_eq_5_52(mech_III):
    """J^-1 = J_n^-1 M_t maps the EE twists onto every joint rate; the legs' rows reproduce the
    terminal links' twists and the internal chains' simple constrained rates are zero (Eqs. 5.27, 5.31)."""
    cfg = pm2e_pin.assemble(mech_III, "III-b")
    J = pm2e_inverse_jacobian(mech_III, cfg)
    assert J.cols == ("e1.rz", "e1.x", "e1.y", "e2.rz", "e2.x", "e2.y")
    constrained = [i for i, r in enumerate(J.rows) if ".constrained" in r]
    assert constrained and np.abs(J.values[constrained]).max() < 1e-12
    jac = pm2e_jacobian(mech_III, cfg)
    assert np.allclose(jac.B("ee1"), np.hstack((np.eye(3), np.zeros((3, 3)))))
    assert np.allclose(jac.M_t.shape, (12, 6))


# ----------------------------------------------------------------------------- a made-up PM2E


@pytest.mark.parametrize("pose", ["home", "open", "twist"])
def test_five_legged_pm2e_exact_equals_finite_differences(five, pose):
    """Five legs, one end-effector serial chain passing two terminal links: the same library code."""
    cfg = pm2e_pin.assemble(five, pose)
    K = pm2e_pin.stiffness(five, cfg, "exact").K.values
    assert np.abs(K - pm2e_pin.stiffness_fd(five, cfg).values).max() < 1e-6 * np.abs(K).max()
    W = static_wrenches(five, cfg, "world").values
    assert np.allclose(W[:3] + W[3:], sum(leg_wrenches(cfg, pm2e_jacobian(five, cfg)).values()), atol=1e-12)


# ----------------------------------------------------------------------------- bad input


def _edited(tmp_path, model, old, new, count=1):
    src = model_path(model).read_text()
    assert old in src
    f = tmp_path / "bad.urdf"
    f.write_text(src.replace(old, new, count))
    return f


def test_internal_chains_that_do_not_form_one_loop(tmp_path):
    f = _edited(tmp_path, "mechanism_III.urdf", 'link="loop23_tip" to="ee2"', 'link="loop23_tip" to="n4"')
    with pytest.raises(pm2e_pin.ModelError, match=r"terminal link on \d internal chains: the internal chains must "
                                                  r"form one closed loop"):
        pm2e_graph(pm2e_pin.load_mechanism(f))


def test_two_end_effectors_on_one_body(tmp_path):
    f = _edited(tmp_path, "mechanism_III.urdf", '<pm2e:end_effector name="ee2" link="ee2">',
                '<pm2e:end_effector name="ee2" link="ee1">')
    with pytest.raises(pm2e_pin.Pm2eError, match=r"both end-effectors are on body 'ee1'"):
        mech = pm2e_pin.load_mechanism(f)
        pm2e_graph(mech)


def test_end_effector_pose_pair_the_loop_cannot_reach(mech_III):
    pose = Pose({"ee1": parse_pose_text("x=0.05,y=0.18", True), "ee2": parse_pose_text("x=0.31,y=0.18", True)},
                name="too far")
    with pytest.raises(pm2e_pin.PoseError, match=r"pose 'too far': unreachable"):
        pm2e_pin.assemble(mech_III, pose)


def test_gripper_opening_changes_the_pose_continuously(mech_IV):
    """Assembly follows the path: the gripping angle of Eq. E.3 at every Table 5.1 pose."""
    for pose in TABLE_5_1:
        cfg = pm2e_pin.assemble(mech_IV, pose)
        x1, x2 = cfg.ee["ee1"].translation[0], cfg.ee["ee2"].translation[0]
        xi = math.acos((x2 - x1) / 0.24)
        assert math.isclose(abs(cfg.joint_value(mech_IV, "loop12_r2")), 2 * xi, abs_tol=1e-9)
