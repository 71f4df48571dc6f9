"""dx = K^-1 w: the wrench input, the sign convention, the drawn deflection, singular K."""
from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS
from support import run

import pm2e_pin
from pm2e_pin.errors import PoseError
from pm2e_pin.statics.cartesian import net_wrench
from pm2e_pin.statics.deflection import WrenchError, applied_wrench, deflected_configurations, deflection, parse_wrench
from pm2e_pin.viz import parts
from pm2e_pin.viz import viewer as viz

DEFLECTED_EE = f"{viz.ROOT}/deflected/ee/"
UNDEFORMED_EE = f"{viz.ROOT}/mechanism/ee/"


def drawn_twist(v: viz.View, ee: str) -> np.ndarray:
    """The twist [dphi; dp] at the reference point that takes the drawn EE to the drawn deflected EE,
    divided by the drawn amplification: read from the scene's transforms."""
    T0 = v.scene.transform(UNDEFORMED_EE + ee)
    T1 = v.scene.transform(DEFLECTED_EE + ee)
    r_local = v.configuration.reference_local[ee]
    r0 = T0[:3, :3] @ r_local + T0[:3, 3]
    r1 = T1[:3, :3] @ r_local + T1[:3, 3]
    dphi = pin.log3(T1[:3, :3] @ T0[:3, :3].T)
    return np.concatenate((dphi, r1 - r0)) / v.scale


def K_and_w_from_the_cli(model: str, pose: str, wrench_text: str, *flags) -> tuple[dict, np.ndarray]:
    data = json.loads(run("stiffness", MODELS / model, "--pose", pose, "--json", *flags).stdout)
    mech = pm2e_pin.load_mechanism(MODELS / model)
    w = parse_wrench(mech, wrench_text)
    assert list(w.axes) == data["axes"]
    return data, w.values


CASES = [("mechanism_I.urdf", "I-a", "fx=1,fy=0.5,mz=0.01", None),
         ("mechanism_I.urdf", "I-d", "fy=-2", 3.0),
         ("griffis_duffy_6ups.urdf", "GD", "fz=-20,mx=0.5,fy=3", None),
         ("griffis_duffy_3rpr.urdf", "GD", "fx=5,mz=0.2", None)]


@pytest.mark.parametrize("model, pose, wrench, scale", CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_drawn_deflection_equals_K_inverse_w_from_pm2e_stiffness(model, pose, wrench, scale):
    data, w = K_and_w_from_the_cli(model, pose, wrench)
    expected = np.linalg.solve(np.array(data["K"]), w)
    v = viz.view(pm2e_pin.load_mechanism(MODELS / model), pose, wrench=wrench, scale=scale)
    assert not v.messages
    if scale is not None:
        assert v.scale == scale
    rows = [("rx", "ry", "rz", "x", "y", "z").index(a) for a in data["axes"]]
    twist = drawn_twist(v, "ee")
    np.testing.assert_allclose(twist[rows], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # a planar deflection stays in the plane
    assert np.abs(np.delete(twist, rows)).max(initial=0.0) <= 1e-12 * np.abs(expected).max()
    np.testing.assert_allclose(v.deflection.twist.values, expected, rtol=1e-9, atol=1e-15)


def test_amplification_is_the_one_given_and_the_legs_follow_the_drawn_end_effector(mech_I):
    v = viz.view(mech_I, "I-a", wrench="fy=1", scale=25.0)
    last = v.deflected[-1]
    for chain in mech_I.chains:  # every leg closes on the drawn, deflected platform
        tip = last.data.oMf[chain.tip_frame].translation
        T = v.scene.transform(DEFLECTED_EE + "ee")
        local = v.configuration.ee["ee"].actInv(v.configuration.data.oMf[chain.tip_frame].translation)
        np.testing.assert_allclose(tip, T[:3, :3] @ local + T[:3, 3], atol=1e-9)
        seg = v.scene.transform(f"{viz.ROOT}/deflected/chains/{chain.name}/link0")
        np.testing.assert_allclose(seg[:3, 3] - seg[:3, 1] / 2, last.data.oMi[chain.base_joint.joint_id].translation,
                                   atol=1e-12)
    assert any("amplified x 25" in text for text, _ in viz.legend_lines(v))


def test_animation_grows_the_deflection_from_zero_to_full_load(mech_I):
    v = viz.view(mech_I, "I-a", wrench="fx=1,fy=0.5", frames=8)
    frames = v.scene.key_frames(DEFLECTED_EE + "ee")
    assert len(frames) == 9
    np.testing.assert_allclose(frames[0], v.scene.transform(UNDEFORMED_EE + "ee"), atol=1e-12)
    np.testing.assert_allclose(frames[-1], v.scene.transform(DEFLECTED_EE + "ee"), atol=1e-12)
    half = frames[4][:2, 3] - frames[0][:2, 3]
    full = frames[-1][:2, 3] - frames[0][:2, 3]
    np.testing.assert_allclose(half, full / 2, rtol=1e-3)  # linear in the load (finite rotation aside)
    assert f"{viz.ROOT}/deflected/chains/leg2/link0" in v.scene.animated()


def test_sign_convention_the_legs_push_back_with_minus_w(mech_I):
    """An external w moves the EE by dx = K^-1 w; re-assembled there, the legs' wrench changes by -w."""
    cfg = pm2e_pin.assemble(mech_I, "I-b")
    result = pm2e_pin.stiffness(mech_I, cfg, loading="exact")  # the consistent derivative
    w = parse_wrench(mech_I, "fx=0.01,fy=-0.02,mz=0.0003")
    d = deflection(mech_I, result, w)
    assert d.twist.values @ w.values > 0  # positive work: the EE gives way along the load
    (moved,) = deflected_configurations(mech_I, cfg, d.twist, 1.0)
    change = net_wrench(mech_I, moved).values - net_wrench(mech_I, cfg).values
    np.testing.assert_allclose(change, -w.values, rtol=2e-3, atol=1e-3 * np.abs(w.values).max())


def test_force_along_y_moves_mechanism_I_along_plus_y(mech_I):
    v = viz.view(mech_I, "I-a", wrench="fy=1")
    assert v.deflection.twist["y"] > 0 and v.deflection.twist["y"] == pytest.approx(1 / v.result.K["y", "y"])


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize("text, problem", [
    ("fz=1", "unknown wrench component 'fz' (names: mz, fx, fy)"),
    ("mx=1", "unknown wrench component 'mx'"),
    ("fx", "'fx' is not name=value"),
    ("fx=a", "'a' is not a number"),
    ("fx=1,fx=2", "wrench component 'fx' given twice"),
    ("fx=inf", "'inf' is not finite"),
])
def test_wrench_with_wrong_axis_names_is_an_error_naming_the_allowed_ones(mech_I, text, problem):
    with pytest.raises(WrenchError) as exc:
        parse_wrench(mech_I, text)
    assert str(exc.value) == f"--wrench: {problem}" or problem in str(exc.value)


def test_spatial_models_take_all_six_components(gd_6ups):
    w = parse_wrench(gd_6ups, "mx=1,my=2,mz=3,fx=4,fy=5,fz=6")
    assert w.axes == ("rx", "ry", "rz", "x", "y", "z") and w["ry"] == 2 and w["z"] == 6


def test_two_end_effector_wrenches_need_a_model_with_two_end_effectors(mech_I):
    with pytest.raises(WrenchError, match="needs a model with two end-effectors \\(this one has 1\\)"):
        applied_wrench(mech_I, None, ("fx=1", None))
    with pytest.raises(WrenchError, match="not both"):
        applied_wrench(mech_I, "fx=1", ("fx=1", None))


def test_singular_K_uses_the_pseudo_inverse_with_a_warning(mech_II):
    v = viz.view(mech_II, "II-a", wrench="fz=1", structural=False)
    K = v.result.K.values
    assert v.deflection.pseudo_inverse and not v.errors
    (warning,) = [m.text for m in v.messages if m.level == "warning" and "singular" in m.text]
    assert "K is singular (rank" in warning and "pseudo-inverse" in warning
    assert np.linalg.matrix_rank(K, tol=1e-8 * np.abs(K).max()) < 6
    np.testing.assert_allclose(K @ v.deflection.twist.values, [0, 0, 0, 0, 0, 1], atol=1e-9)  # w is balanced
    assert v.scene.has_object(f"{viz.ROOT}/mechanism/chains/leg1/link0")
    assert v.scene.has_object(DEFLECTED_EE + "ee/reference")


def test_lower_mobility_deflection_shows_the_displaced_end_effector_without_legs(mech_II):
    v = viz.view(mech_II, "II-a", wrench="fz=1,mx=0.1")
    assert not v.deflection.pseudo_inverse and not v.deflected
    assert any("legs not re-assembled" in m.text and "structural deformation" in m.text for m in v.messages)
    assert not v.scene.paths(f"{viz.ROOT}/deflected/chains")
    edges = v.scene.paths(DEFLECTED_EE + "ee/edge")
    assert len(edges) == 3  # the platform's outline moves with it, rigidly
    for path in edges:
        np.testing.assert_allclose(v.scene.transform(path), v.scene.transform(path.replace("deflected", "mechanism")))
    data, w = K_and_w_from_the_cli("mechanism_II.urdf", "II-a", "fz=1,mx=0.1")
    np.testing.assert_allclose(drawn_twist(v, "ee"), np.linalg.solve(np.array(data["K"]), w), rtol=1e-8)
    with pytest.raises(PoseError, match="unreachable"):
        deflected_configurations(mech_II, v.configuration, v.deflection.twist, v.scale)


# ----------------------------------------------------------------------------- two end-effectors


def pm2e_K_and_w(model: str, pose: str, ee_wrenches: tuple, *flags) -> tuple[dict, np.ndarray]:
    """K (12x12 or 6x6, ``e1.* e2.*``) from ``pm2e stiffness --json`` and the wrench on its axes."""
    data = json.loads(run("stiffness", MODELS / model, "--pose", pose, "--json", *flags).stdout)
    mech = pm2e_pin.load_mechanism(MODELS / model)
    w = applied_wrench(mech, None, ee_wrenches)
    assert list(w.axes) == data["axes"]
    return data, w.values


def assert_drawn_deflection_of_each_end_effector(v: viz.View, axes: list, expected: np.ndarray) -> None:
    """Each EE's drawn twist (from the scene's transforms) is its part of ``expected``."""
    for n, ee in enumerate(v.mechanism.end_effectors):
        mine = [k for k, a in enumerate(axes) if a.startswith(f"e{n + 1}.")]
        rows = [("rx", "ry", "rz", "x", "y", "z").index(axes[k].split(".")[1]) for k in mine]
        twist = drawn_twist(v, ee)
        top = np.abs(expected).max()
        np.testing.assert_allclose(twist[rows], expected[mine], rtol=1e-9, atol=1e-12 * top)
        assert np.abs(np.delete(twist, rows)).max(initial=0.0) <= 1e-12 * top  # planar: stays in the plane


PM2E_CASES = [("mechanism_IV.urdf", "IV-a", ("fz=-1", "fz=-1")),
              ("mechanism_IV.urdf", "IV-c", ("fx=0.5,my=0.01", "fy=-0.3,mz=0.002")),
              ("pm2e_five_legs.urdf", "home", ("fx=1", "fy=-0.5,mz=0.002")),
              ("pm2e_five_legs.urdf", "home", (None, "fx=-2"))]


@pytest.mark.parametrize("model, pose, wrenches", PM2E_CASES, ids=[f"{c[0]}-{c[1]}-{k}" for k, c in
                                                                   enumerate(PM2E_CASES)])
def test_drawn_deflection_of_both_end_effectors_equals_K_inverse_w_from_pm2e_stiffness(model, pose, wrenches):
    data, w = pm2e_K_and_w(model, pose, wrenches)
    assert len(data["axes"]) in (6, 12)
    expected = np.linalg.solve(np.array(data["K"]), w)
    v = viz.view(pm2e_pin.load_mechanism(MODELS / model), pose, ee_wrenches=wrenches)
    assert not v.errors and not v.deflection.pseudo_inverse
    assert_drawn_deflection_of_each_end_effector(v, data["axes"], expected)
    np.testing.assert_allclose(v.deflection.twist.values, expected, rtol=1e-9, atol=1e-15)


@pytest.mark.parametrize("loading, free", [("thesis", ["e2.rz"]), ("none", ["e1.rz", "e2.rz"])])
def test_mechanism_III_end_effector_rotations_are_free_pseudo_inverse_with_a_clear_warning(loading, free):
    """Mechanism III: the chains meet each end-effector in zero-stiffness revolutes through its
    reference point, so K has no stiffness in e1.rz, e2.rz (thesis: the loading term gives e1.rz
    some, Eq. 6.34). The deflection is the minimum-norm one, K^+ w."""
    wrenches = ("fx=1,fy=0.2", "fx=-1")
    data, w = pm2e_K_and_w("mechanism_III.urdf", "III-b", wrenches, "--loading", loading)
    K = np.array(data["K"])
    expected = np.linalg.lstsq(K, w, rcond=1e-10)[0]  # free directions are axes: the same for any length scaling
    np.testing.assert_allclose(K @ expected, w, atol=1e-9)  # w is balanced (no moment on a free rotation)
    v = viz.view(pm2e_pin.load_mechanism(MODELS / "mechanism_III.urdf"), "III-b", ee_wrenches=wrenches,
                 loading=loading)
    assert v.deflection.pseudo_inverse and not v.errors
    (warning,) = [m.text for m in v.messages if "singular" in m.text]
    listed = " and ".join(f"{a} (ee{a[1]}'s rotation is free)" for a in free)
    assert f"no stiffness along {listed}; the deflection uses the pseudo-inverse" in warning, warning
    assert "cannot balance" not in warning
    for a in free:
        assert v.deflection.twist[a] == 0.0
    assert_drawn_deflection_of_each_end_effector(v, data["axes"], expected)
    assert v.deflected  # the legs and the loop follow: the free rotations are mechanism motions


def test_a_moment_on_a_free_rotation_is_reported_as_not_balanced(mech_III):
    v = viz.view(mech_III, "III-a", ee_wrenches=(None, "mz=0.01"))
    (warning,) = [m.text for m in v.messages if "singular" in m.text]
    assert "the part of the wrench K cannot balance (e2.rz=0.01) is ignored" in warning
    assert not np.any(v.deflection.twist.values) and v.scale == 1.0  # no displacement, no noise amplified


@pytest.mark.parametrize("model, pose, wrenches", [("mechanism_III.urdf", "III-c", ("fx=1", "fy=-1")),
                                                   ("pm2e_five_legs.urdf", "home", ("fx=1", "fy=-0.5"))])
def test_legs_and_internal_loop_are_re_assembled_on_the_drawn_displaced_bodies(model, pose, wrenches):
    mech = pm2e_pin.load_mechanism(MODELS / model)
    v = viz.view(mech, pose, ee_wrenches=wrenches, frames=4)
    assert len(v.deflected) == 4 and not [m for m in v.messages if "re-assembled" in m.text]
    last, cfg = v.deflected[-1], v.configuration

    def drawn(link: str) -> str:
        ee = next((n for n, e in mech.end_effectors.items() if e.link == link), None)
        return DEFLECTED_EE + ee if ee else f"{viz.ROOT}/deflected/bodies/{link}"

    internal = [c for c in mech.chains if not parts.is_leg(mech, c)]
    assert len(internal) >= 4
    for chain in mech.chains:  # each chain's tip and start sit where the drawn displaced bodies carry them
        ends = [(chain.end, cfg.data.oMf[chain.tip_frame].translation, last.data.oMf[chain.tip_frame].translation)]
        if chain in internal:
            ends.append((chain.start, parts.joint_origin(mech, cfg, chain.base_joint),
                         parts.joint_origin(mech, last, chain.base_joint)))
        for link, before, after in ends:
            own = cfg.data.oMf[mech.model.getFrameId(link)]
            T = v.scene.transform(drawn(link))
            np.testing.assert_allclose(T[:3, :3] @ own.actInv(before) + T[:3, 3], after, atol=1e-9)
    for chain in internal:  # the loop is drawn re-assembled, and animated
        for k in parts.drawn_segments(mech, cfg, 1.0)[chain.name]:
            path = f"{viz.ROOT}/deflected/chains/{chain.name}/link{k}"
            seg = v.scene.transform(path)
            pts = parts.chain_points(last, chain)
            np.testing.assert_allclose(seg[:3, 3] - seg[:3, 1] / 2, pts[k], atol=1e-12)
            assert path in v.scene.animated()


def test_mechanism_IV_constrained_directions_move_by_deformation_only_the_end_effectors_are_drawn(mech_IV):
    v = viz.view(mech_IV, "IV-a", ee_wrenches=("fz=-1", "fz=-1"))
    assert not v.deflection.pseudo_inverse and not v.deflected
    (m,) = v.messages
    assert m.level == "warning" and m.text.startswith("legs and internal chains not re-assembled at the deflected "
                                                      "poses (unreachable")
    assert "only structural deformation allows; showing the displaced end-effectors alone" in m.text
    assert not v.scene.paths(f"{viz.ROOT}/deflected/chains") and not v.scene.paths(f"{viz.ROOT}/deflected/bodies")
    for ee in mech_IV.end_effectors:
        assert v.scene.has_object(DEFLECTED_EE + ee + "/reference")
        assert v.scene.has_object(DEFLECTED_EE + ee + "/measurement/z_shaft")
        assert len(v.scene.key_frames(DEFLECTED_EE + ee)) == viz.FRAMES + 1
    with pytest.raises(PoseError, match="unreachable"):
        deflected_configurations(mech_IV, v.configuration, v.deflection.twist, v.scale)


def test_a_stiff_regular_joint_is_not_a_singular_k():
    """A 1e9 N/m actuator beside Mechanism I's 1e3 N/m ones (a stiffness ratio of 1e6, regular: its K has
    full rank) gives no singularity warning; a free direction (a zero-stiffness joint) still does."""
    from pm2e_pin.model.extension import JointRole
    from pm2e_pin.statics.deflection import stiffness_warning
    stiff = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf",
                                    joint_stiffness={"leg1_p": JointRole("leg1_p", "actuated", 1e9)})
    cfg = pm2e_pin.assemble(stiff, "I-a")
    result = pm2e_pin.stiffness(stiff, cfg, "thesis")
    assert np.linalg.matrix_rank(result.K.values) == 3 and stiffness_warning(stiff, result) is None
    free = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf",
                                   joint_stiffness={"leg1_p": JointRole("leg1_p", "zero_stiffness")})
    result = pm2e_pin.stiffness(free, pm2e_pin.assemble(free, "I-a"), "none")
    assert stiffness_warning(free, result).startswith("K is singular (rank 2 of 3")
