"""Eq. 2.43 and its loading variants against the published matrices and against physics."""
from __future__ import annotations

import numpy as np
import pytest
from conftest import model_path
from lxml import etree
from printed import assert_published
from support import MECH_I_POSES

import pm2e_pin
from pm2e_pin.kinematics.screws import skew, twist_shift
from pm2e_pin.model.extension import NS
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.joint_space import spring_torques
from pm2e_pin.studies.published import RESOLUTIONS, TABLE_3_2
from pm2e_pin.statics.options import AnalysisOptions

# ----------------------------------------------------------------------------- published matrices


def test_eq_3_27_mechanism_I_benchmark_pose_I_a(mech_I):
    K = stiffness(mech_I, pm2e_pin.assemble(mech_I, "I-a"), "none").K
    assert K.rows == ("rz", "x", "y")
    assert_published(K.values, "Eq. 3.27")


def test_eq_3_28_mechanism_I_loaded_pose_I_a(mech_I):
    K = stiffness(mech_I, pm2e_pin.assemble(mech_I, "I-a"), "thesis").K
    assert_published(K.values, "Eq. 3.28")


def test_eq_4_32_griffis_duffy_3rpr_symmetric(gd_3rpr):
    K = stiffness(gd_3rpr, pm2e_pin.assemble(gd_3rpr, "GD"), "thesis").K
    assert_published(K.values, "Eq. 4.32")


def test_eq_4_33_griffis_duffy_3rpr_base_moment_arm(gd_3rpr):
    K = stiffness(gd_3rpr, pm2e_pin.assemble(gd_3rpr, "GD"), "thesis", moment_arm="base").K
    assert_published(K.values, "Eq. 4.33")


def test_eq_4_34_griffis_duffy_6ups_symmetric(gd_6ups):
    K = stiffness(gd_6ups, pm2e_pin.assemble(gd_6ups, "GD"), "thesis").K
    assert K.rows == ("rx", "ry", "rz", "x", "y", "z")
    assert_published(K.values, "Eq. 4.34")


def test_eq_4_35_griffis_duffy_6ups_base_moment_arm(gd_6ups):
    K = stiffness(gd_6ups, pm2e_pin.assemble(gd_6ups, "GD"), "thesis", moment_arm="base").K
    assert_published(K.values, "Eq. 4.35")


def test_sect_3_3_1_minimum_diagonal_and_thresholds(mech_I):
    """Sect. 3.3.1: k_phi,min = 0.180 (computed 0.1755, THESIS-NOTES), k_p,min = 1.9e2,
    thresholds 0.0027 N m and 0.117 N by Eqs. 3.24-3.25 with the resolutions of 3.20-3.21."""
    diags = [np.diag(stiffness(mech_I, pm2e_pin.assemble(mech_I, p), "thesis").K.values) for p in MECH_I_POSES]
    k_phi = min(d[0] for d in diags)
    k_p = min(min(d[1:]) for d in diags)
    assert round(k_phi, 4) == 0.1755
    assert round(k_p, 1) == 194.1 and round(k_p, -1) == 190
    assert round(k_phi / 80 + 2 / 4000, 4) == 0.0027
    assert round(k_p / 2000 + 2 / 100, 3) == 0.117
    eps = RESOLUTIONS  # Eqs. 3.20-3.21 as the package holds them
    assert (eps["eps_dphi"], eps["eps_dp"], eps["eps_m"], eps["eps_f"]) == (1 / 80, 1 / 2000, 1 / 4000, 1 / 100)


# ----------------------------------------------------------------------------- physics


@pytest.mark.parametrize("pose", MECH_I_POSES)
def test_unloaded_K_is_symmetric_positive_semidefinite(mech_I, pose):
    K = stiffness(mech_I, pm2e_pin.assemble(mech_I, pose), "none").K.values
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.linalg.eigvalsh(K).min() > -1e-9 * np.abs(K).max()


def test_unloaded_K_of_6ups_is_symmetric_positive_definite(gd_6ups):
    K = stiffness(gd_6ups, pm2e_pin.assemble(gd_6ups, "GD"), "none").K.values
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.linalg.eigvalsh(K).min() > 0


def test_thesis_K_of_mechanism_I_is_symmetric_at_every_pose(mech_I):
    """Sect. 3.4: all loaded matrices of Ch. 3 come out symmetric."""
    for pose in MECH_I_POSES:
        K = stiffness(mech_I, pm2e_pin.assemble(mech_I, pose), "thesis").K.values
        assert np.allclose(K, K.T, rtol=0, atol=1e-9 * np.abs(K).max()), pose


def _with_reference(path, xyz, tmp_path):
    doc = etree.parse(str(path))
    ns = {"pm2e": NS}
    ref = doc.find(".//pm2e:end_effector/pm2e:reference", ns)
    for attr in list(ref.attrib):
        del ref.attrib[attr]
    ref.set("xyz", " ".join(map(str, xyz)))
    out = tmp_path / path.name
    doc.write(str(out))
    return out


@pytest.mark.parametrize("model, pose, offset", [
    ("mechanism_I.urdf", "I-d", (0.03, -0.02, 0.0)),
    ("griffis_duffy_6ups.urdf", "GD", (0.01, 0.02, -0.015)),
])
def test_moving_the_reference_point_transforms_unloaded_K_by_the_adjoint(tmp_path, model, pose, offset):
    base = pm2e_pin.load_mechanism(model_path(model))
    cfg1 = pm2e_pin.assemble(base, pose)
    r1_local = cfg1.reference_local["ee"]
    moved = pm2e_pin.load_mechanism(_with_reference(model_path(model), r1_local + np.array(offset), tmp_path))
    cfg2 = pm2e_pin.assemble(moved, pose)
    K1 = stiffness(base, cfg1, "none").K.values
    K2 = stiffness(moved, cfg2, "none").K.values
    d = cfg2.reference_point("ee") - cfg1.reference_point("ee")
    Ad = np.linalg.inv(twist_shift(d))  # twists at r2 -> twists at r1
    rows = [2, 3, 4] if base.planar else list(range(6))
    Ad = Ad[np.ix_(rows, rows)]
    assert np.allclose(K2, Ad.T @ K1 @ Ad, rtol=1e-9, atol=1e-9 * np.abs(K1).max())


def _reversed_legs(path, tmp_path):
    """The same model with the loops, joints and links written in reverse order."""
    doc = etree.parse(str(path))
    root = doc.getroot()
    for tag in ("link", "joint", f"{{{NS}}}loop", f"{{{NS}}}joint"):
        els = root.findall(tag)
        for el in els:
            root.remove(el)
        for el in reversed(els):
            root.append(el)
    out = tmp_path / ("reversed_" + path.name)
    doc.write(str(out))
    return out


@pytest.mark.parametrize("model, pose", [("mechanism_I.urdf", "I-d"), ("griffis_duffy_6ups.urdf", "GD")])
@pytest.mark.parametrize("loading", ["thesis", "exact", "none"])
def test_K_does_not_depend_on_the_order_of_the_legs(tmp_path, model, pose, loading):
    a = pm2e_pin.load_mechanism(model_path(model))
    b = pm2e_pin.load_mechanism(_reversed_legs(model_path(model), tmp_path))
    assert [c.name for c in b.chains] == list(reversed([c.name for c in a.chains]))
    Ka = stiffness(a, pm2e_pin.assemble(a, pose), loading).K.values
    Kb = stiffness(b, pm2e_pin.assemble(b, pose), loading).K.values
    assert np.allclose(Ka, Kb, rtol=1e-9, atol=1e-9 * np.abs(Ka).max())


def _moment_arm_term(mech, cfg, result):
    """sum_i [(F_i . a_i) I - a_i F_i^T] in the rotational block (DESIGN.md), in analysis axes."""
    r = cfg.reference_point("ee")
    M = np.zeros((3, 3))
    for chain in mech.chains:
        W = np.zeros(6)
        rows = [2, 3, 4] if mech.planar else list(range(6))
        W[rows] = result.chain_wrenches[chain.name].values
        F = W[3:]
        a = cfg.data.oMf[chain.tip_frame].translation - r
        M += np.dot(F, a) * np.eye(3) - np.outer(a, F)
    return M[2, 2] if mech.planar else M


@pytest.mark.parametrize("pose", MECH_I_POSES)
def test_thesis_and_exact_differ_by_the_moment_arm_term_planar(mech_I, pose):
    cfg = pm2e_pin.assemble(mech_I, pose)
    thesis, exact = stiffness(mech_I, cfg, "thesis"), stiffness(mech_I, cfg, "exact")
    diff = exact.K.values - thesis.K.values
    expected = np.zeros((3, 3))
    expected[0, 0] = _moment_arm_term(mech_I, cfg, thesis)
    assert np.allclose(diff, expected, rtol=0, atol=1e-9 * np.abs(thesis.K.values).max())


def test_thesis_and_exact_differ_by_the_moment_arm_term_spatial(gd_6ups):
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    thesis, exact = stiffness(gd_6ups, cfg, "thesis"), stiffness(gd_6ups, cfg, "exact")
    diff = exact.K.values - thesis.K.values
    expected = np.zeros((6, 6))
    expected[:3, :3] = _moment_arm_term(gd_6ups, cfg, thesis)
    assert np.allclose(diff, expected, rtol=0, atol=1e-9 * np.abs(thesis.K.values).max())
    assert not np.allclose(exact.K.values[:3, :3], exact.K.values[:3, :3].T)  # loaded: not symmetric


def test_design_md_figures_for_the_rotational_entry(mech_I, gd_3rpr):
    """DESIGN.md: I-a thesis 0.176 / exact 0.80 N m/rad; Griffis-Duffy 3-RPR 757.5 / 47.0."""
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    assert round(stiffness(mech_I, cfg, "exact").K["rz", "rz"], 2) == 0.80
    cfg = pm2e_pin.assemble(gd_3rpr, "GD")
    assert round(stiffness(gd_3rpr, cfg, "exact").K["rz", "rz"], 1) == 47.0


def test_net_wrench_is_the_sum_of_the_spring_forces(mech_I):
    """The net wrench equals the springs' forces -k (q - q0) along each leg, summed at p."""
    cfg = pm2e_pin.assemble(mech_I, "I-c")
    result = stiffness(mech_I, cfg, "none")
    total = np.zeros(3)
    p = cfg.reference_point("ee")
    for chain in mech_I.chains:
        tau = spring_torques(cfg, chain)[1]
        A = cfg.data.oMf[chain.tip_frame].translation
        B = cfg.data.oMi[chain.base_joint.joint_id].translation
        s = (A - B) / np.linalg.norm(A - B)
        f = tau * s
        m = np.cross(A - p, f)
        total += np.array([m[2], f[0], f[1]])
    assert np.allclose(result.wrench.values, total, atol=1e-12)


def test_spring_at_its_free_length_gives_no_loading(tmp_path):
    """With every spring at rest length the loading term vanishes for every variant."""
    mech = pm2e_pin.load_mechanism(model_path("mechanism_I.urdf"))
    cfg = pm2e_pin.assemble(mech, "I-b")
    lengths = {c.name: cfg.q[c.joints[1].idx_q] for c in mech.chains}
    doc = etree.parse(str(model_path("mechanism_I.urdf")))
    for el in doc.getroot().iter(f"{{{NS}}}joint"):
        if el.get("role") == "passive_compliant":
            el.set("rest", repr(float(lengths[el.get("name").split("_")[0]])))
    out = tmp_path / "rest.urdf"
    doc.write(str(out))
    rest = pm2e_pin.load_mechanism(out)
    cfg = pm2e_pin.assemble(rest, "I-b")
    for loading in ("thesis", "exact"):
        r = stiffness(rest, cfg, loading)
        assert np.allclose(r.loading_part.values, 0, atol=1e-12)
        assert np.allclose(r.wrench.values, 0, atol=1e-12)


def test_stiffness_rejects_unknown_options(mech_I):
    cfg = pm2e_pin.assemble(mech_I, "I-a")
    with pytest.raises(pm2e_pin.StiffnessError, match="loading"):
        stiffness(mech_I, cfg, "bogus")
    with pytest.raises(pm2e_pin.StiffnessError, match="base-point"):
        stiffness(mech_I, cfg, "exact", moment_arm="base")


def test_skew_is_the_cross_product():
    a, b = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.1, -4.0])
    assert np.allclose(skew(a) @ b, np.cross(a, b))


def test_exact_K_is_symmetric_at_an_equilibrium(gd_6ups):
    """Away from equilibrium the exact rotational block is not symmetric; where the net
    wrench vanishes (found by Newton steps dx = K^-1 W) it is."""
    from pm2e_pin.model.poses import Pose, displaced

    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    for _ in range(12):
        res = stiffness(gd_6ups, cfg, "exact")
        if np.abs(res.wrench.values).max() < 1e-8:
            break
        dx = np.linalg.solve(res.K.values, res.wrench.values)
        pose = Pose({"ee": displaced(cfg.ee["ee"], dx, cfg.reference_point("ee"))})
        cfg = pm2e_pin.assemble(gd_6ups, pose, start=cfg, reference=cfg.reference_local)
    K = stiffness(gd_6ups, cfg, "exact").K.values
    assert np.abs(stiffness(gd_6ups, cfg, "exact").wrench.values).max() < 1e-8  # N, from ~1e3
    assert np.allclose(K, K.T, rtol=0, atol=1e-8 * np.abs(K).max())


# ----------------------------------------------------------------------------- Mechanism II (Ch. 3)

MECH_II_POSES = list(TABLE_3_2)


def test_eq_3_29_mechanism_II_loading_without_structural_compliance(mech_II):
    """33 of 36 entries; THESIS-NOTES: K(y,y) and K(y,z) come out 98.447 and 78.826 (printed 98.5,
    78.9), no single printed parameter explains it without breaking Eq. 3.30 (studies/published.py)."""
    K = stiffness(mech_II, pm2e_pin.assemble(mech_II, "II-a"), "thesis", structural=False).K
    assert K.rows == ("rx", "ry", "rz", "x", "y", "z")
    assert_published(K.values, "Eq. 3.29")


def test_eq_3_30_mechanism_II_loading_and_structural_compliance(mech_II):
    K = stiffness(mech_II, pm2e_pin.assemble(mech_II, "II-a"), "thesis", structural=True).K
    assert_published(K.values, "Eq. 3.30")


def test_sect_3_3_2_minimum_diagonal_and_thresholds(mech_II):
    """k_phi,min and k_p,min over Table 3.2: 0.9529 N m/rad and 76.50 N/m (THESIS-NOTES: 0.953,
    76.5; the thesis prints them truncated, 0.95 and 76), and the thresholds of Eqs. 3.24-3.25
    computed from them, 0.0124 N m and 0.058 N as printed."""
    diags = [np.diag(stiffness(mech_II, pm2e_pin.assemble(mech_II, p), "thesis").K.values) for p in MECH_II_POSES]
    k_phi, k_p = min(min(d[:3]) for d in diags), min(min(d[3:]) for d in diags)
    assert round(k_phi, 4) == 0.9529 and round(k_p, 2) == 76.50
    assert round(k_phi / 80 + 2 / 4000, 4) == 0.0124 and round(k_p / 2000 + 2 / 100, 3) == 0.058


def test_mechanism_II_K_is_full_rank_although_each_leg_is_singular(mech_II):
    """Sect. 3.4: Eq. 3.30 is full rank; each leg's stiffness is singular (zero-stiffness joints)."""
    from pm2e_pin.kinematics.jacobians import chain_screws
    from pm2e_pin.statics.joint_space import elastic_joint_stiffness

    cfg = pm2e_pin.assemble(mech_II, "II-a")
    for loading in ("thesis", "none"):
        K = stiffness(mech_II, cfg, loading, structural=True).K.values
        assert np.linalg.matrix_rank(K) == 6
    for chain in mech_II.chains:
        s = chain_screws(mech_II, cfg, chain)
        Je = s.elastic_inverse_jacobian
        K_leg = Je.T @ elastic_joint_stiffness(mech_II, cfg, s, AnalysisOptions(structural=True)) @ Je
        assert np.linalg.matrix_rank(K_leg, tol=1e-9 * np.abs(K_leg).max()) == 4  # 6 - Z_i, Z_i = 2


@pytest.mark.parametrize("pose", MECH_II_POSES)
def test_mechanism_II_unloaded_K_is_symmetric_positive_definite(mech_II, pose):
    K = stiffness(mech_II, pm2e_pin.assemble(mech_II, pose), "none", structural=True).K.values
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.linalg.eigvalsh(K).min() > 0


def test_rrr_1dof_of_sect_2_3(rrr):
    """The 3-RRR of Sect. 2.3: actuated, compliant and zero-stiffness joint per leg, Z_i = 1,
    five elastic coordinates per leg (Eq. 2.58), a full-rank K with structural compliance."""
    from pm2e_pin.kinematics.jacobians import chain_screws, mobility

    cfg = pm2e_pin.assemble(rrr, "low")
    for chain in rrr.chains:
        s = chain_screws(rrr, cfg, chain)
        assert s.elastic == [0, 1, 3, 4, 5]
    mob = mobility(rrr, cfg)
    assert mob.dof == 1 and mob.overconstrained
    K = stiffness(rrr, cfg, "thesis").K.values
    assert np.linalg.matrix_rank(K) == 6
    K0 = stiffness(rrr, cfg, "none").K.values
    assert np.allclose(K0, K0.T, atol=1e-10 * np.abs(K0).max()) and np.linalg.eigvalsh(K0).min() > 0


def test_complement_derivative_follows_the_orthogonal_complement():
    """d(Tc Tc^T) of the orthonormal complement equals its finite-difference derivative."""
    from pm2e_pin.statics.loading import complement_derivative

    rng = np.random.default_rng(4)
    Tp, dTp = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))

    def projector(A):
        u = np.linalg.svd(A)[0][:, A.shape[1]:]
        return u @ u.T

    Tc = np.linalg.svd(Tp)[0][:, 3:]
    dTc = complement_derivative(Tp, Tc, dTp[:, :, None])[:, :, 0]
    h = 1e-6
    fd = (projector(Tp + h * dTp) - projector(Tp - h * dTp)) / (2 * h)
    assert np.allclose(dTc @ Tc.T + Tc @ dTc.T, fd, atol=1e-7)
    assert np.allclose(Tp.T @ dTc + dTp.T @ Tc, 0, atol=1e-12)  # stays orthogonal to Tp


@pytest.mark.parametrize("model, pose", [("mechanism_II.urdf", "II-c"), ("griffis_duffy_6ups.urdf", "GD")])
def test_exact_at_the_reference_point_equals_exact_in_spatial_form(model, pose):
    """Two forms of the rigid model's exact derivative (no structural compliance: Eq. 3.18, the
    virtual joints carrying nothing) agree: at the body-fixed reference point directly, and with
    world-origin twists mapped to the point with the moment-arm term -skew(f). (Not with the
    default rule for twists of restriction: an orthogonal complement depends on the point at
    which it is taken, docs/structural-compliance.md.)"""
    from pm2e_pin.kinematics.jacobians import chain_screws
    from pm2e_pin.kinematics.screws import skew
    from pm2e_pin.statics.joint_space import chain_torques
    from pm2e_pin.statics.loading import SPATIAL, chain_loading_term

    mech = pm2e_pin.load_mechanism(model_path(model))
    cfg = pm2e_pin.assemble(mech, pose)
    res = stiffness(mech, cfg, "exact", structural=False)
    r = cfg.reference_point("ee")
    K0 = np.zeros((6, 6))
    for chain in mech.chains:
        s = chain_screws(mech, cfg, chain, reference=np.zeros(3))
        K0 += chain_loading_term(mech, cfg, s, chain_torques(cfg, s), SPATIAL)
    X = np.linalg.inv(twist_shift(r))  # twists at r -> twists at the origin
    f = res.wrench.values[3:]
    arm = np.zeros((6, 6))
    arm[:3, 3:] = -skew(f)
    assert np.allclose(res.loading_part.values, X.T @ K0 @ X + arm, atol=1e-9 * np.abs(res.K.values).max())


@pytest.mark.parametrize("rule_name", ["THESIS", "THESIS_BASE_ARM", "EXACT"])
def test_closed_form_loading_matrix_equals_the_contracted_twist_derivatives(gd_6ups, rule_name):
    """loading_form (the fast path of the loading term) is W . d t_j / d q_k of twist_derivatives."""
    from pm2e_pin.kinematics.jacobians import chain_screws
    from pm2e_pin.statics import loading as cs
    from pm2e_pin.statics.joint_space import chain_torques
    rule = getattr(cs, rule_name)
    cfg = pm2e_pin.assemble(gd_6ups, "GD")
    for chain in gd_6ups.chains:
        s = chain_screws(gd_6ups, cfg, chain)
        W = s.inverse_jacobian.T @ chain_torques(cfg, s)
        dP = cs.anchor_rates(s, rule, cfg)
        dT = cs.twist_derivatives(s.spatial, s.restriction, list(s.rows), s.reference, dP, "constant")
        assert np.abs(W).max() > 1.0  # the legs are loaded
        assert np.allclose(cs.loading_form(s.spatial, W, s.reference, dP), np.einsum("ajk,a->jk", dT, W),
                           atol=1e-12)


@pytest.mark.parametrize("loading", ["thesis", "exact"])
def test_mechanism_I_is_its_two_force_members_in_closed_form(loading):
    """Over a 20 x 20 grid of Mechanism I's workspace, the map's K equals the closed form of three
    preloaded two-force members (scripts/benchmark.py's limit row, the geometry read from the model file):
    the exact tangent, and the thesis's loading term without the -t rho.u of the rotation (measured:
    5e-13 of max |K|, every one of the 400 poses reachable)."""
    import importlib.util

    from conftest import MODELS, ROOT

    from pm2e_pin.studies.grids import make_grid
    spec = importlib.util.spec_from_file_location("benchmark", ROOT / "scripts" / "benchmark.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    grid = make_grid(mech, "x=0.12:0.24:20,y=0.10:0.20:20", "rz=0.05")
    (R, p), = grid.placements().values()
    K = bench.closed_form_K(bench.mechanism_I_geometry(mech), p[:, 0], p[:, 1], np.arctan2(R[:, 1, 0], R[:, 0, 0]),
                            loading)
    m = pm2e_pin.stiffness_map(mech, grid, loading=loading, progress=False)
    assert m.reachable.all()
    assert np.abs(m.K - K).max() < 1e-11 * np.abs(K).max()
