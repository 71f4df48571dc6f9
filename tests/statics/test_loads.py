"""Load sources (statics/loads.py) and who holds the pose against them (statics/cartesian.py).

The closed-form check of the sources is the planar 2R arm of ``models/arm_2r.urdf``: two servo
revolutes, link masses, a payload at the tip, an external force there. The spring-loaded
Mechanism I holding an external force is in ``test_large_deflection.py`` (a passive mechanism
holds a load only where it deflects to).
"""
from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

import numpy as np
import pytest
from conftest import MODELS
from support import run, scaled_error, with_inertials

import pm2e_pin
from pm2e_pin.errors import LoadError, StiffnessError
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.loads import Loads, check_loads

G = 9.81


def arm():
    """The arm and its data, read from the model file (not retyped)."""
    mech = pm2e_pin.load_mechanism(MODELS / "arm_2r.urdf")
    model = mech.model
    inertia = {name: model.inertias[model.getJointId(name)] for name in ("shoulder", "elbow")}
    tip = mech.model.inertias[mech.bodies["tip"].joint_id].mass
    l1 = model.jointPlacements[model.getJointId("elbow")].translation[0]
    l2 = model.frames[model.getFrameId("link2_end")].placement.translation[0]
    k = np.diag([j.role.stiffness for j in mech.chains[0].joints])
    return mech, dict(l1=l1, l2=l2, m1=inertia["shoulder"].mass, c1=inertia["shoulder"].lever[0],
                      m2=inertia["elbow"].mass, c2=inertia["elbow"].lever[0], mp=tip, k=k)


def closed_form(a: dict, q1: float, q2: float, f: np.ndarray):
    """K and the servo torques of the 2R arm holding its weight, its payload m_p and a force f at the tip.

    Joint angles q, tip p(q) = l1 (c1, s1) + l2 (c12, s12); the potential of gravity (g down -y)
    V_g = g (m1 a1 s1 + m2 (l1 s1 + a2 s12) + m_p p_y). The servos hold q:
    K_q (q - r) + dV_g/dq = J^T f (J = dp/dq), so their torques are tau = dV_g/dq - J^T f.
    A probe force df moves the tip by dp = J dq with
        (K_q + d2V_g/dq2 - f_x d2p_x/dq2 - f_y d2p_y/dq2) dq = J^T df,
    so K = J^-T (K_q + d2V_g/dq2 - f_x d2p_x/dq2 - f_y d2p_y/dq2) J^-1: the servo stiffness mapped,
    minus the gravity and load terms (here d2 cos(s)/dq2 = -cos(s) ds ds^T, s = q1 or q1 + q2).
    """
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q1 + q2), np.cos(q1 + q2)
    l1, l2 = a["l1"], a["l2"]
    J = np.array([[-l1 * s1 - l2 * s12, -l2 * s12], [l1 * c1 + l2 * c12, l2 * c12]])
    e1, ones = np.array([[1.0, 0.0], [0.0, 0.0]]), np.ones((2, 2))
    Hx = -l1 * c1 * e1 - l2 * c12 * ones
    Hy = -l1 * s1 * e1 - l2 * s12 * ones
    HV = G * (a["m1"] * (-a["c1"] * s1) * e1 + a["m2"] * (-l1 * s1 * e1 - a["c2"] * s12 * ones) + a["mp"] * Hy)
    dV = G * np.array([a["m1"] * a["c1"] * c1 + a["m2"] * (l1 * c1 + a["c2"] * c12) + a["mp"] * (l1 * c1 + l2 * c12),
                       a["m2"] * a["c2"] * c12 + a["mp"] * l2 * c12])
    Jinv = np.linalg.inv(J)
    return Jinv.T @ (a["k"] + HV - f[0] * Hx - f[1] * Hy) @ Jinv, dV - J.T @ f


@pytest.mark.parametrize("loading", ["exact", "thesis"])
def test_a_2r_arm_holding_its_weight_a_payload_and_a_force(loading):
    mech, a = arm()
    f = np.array([1.5, -2.0])
    loads = Loads({"tip": np.array([0, 0, 0, f[0], f[1], 0.0])}, np.array([0.0, -G, 0.0]))
    for pose in mech.poses:
        cfg = pm2e_pin.assemble(mech, pose)
        q1, q2 = (cfg.q[j.idx_q] for j in mech.chains[0].joints)
        K, tau = closed_form(a, q1, q2, f)
        result = stiffness(mech, cfg, loading, loads=loads)
        assert result.axes == ("x", "y")
        assert np.abs(result.K.values - K).max() < 1e-14 * np.abs(K).max(), pose  # measured: 7e-16
        torques = [result.joint_torques[n] for n in ("shoulder", "elbow")]
        assert np.abs(np.array(torques) - tau).max() < 1e-12 * np.abs(tau).max(), pose
        # the mechanism's wrench on the tip: the payload's weight and the force, held
        assert np.allclose(result.wrench.values, -f + np.array([0.0, a["mp"] * G]), rtol=0, atol=1e-12)


def test_loading_none_keeps_the_elastic_part_only():
    """``none`` drops every loading term, the loads' too: K is J^-T K_q J^-1 whatever the load."""
    mech, a = arm()
    cfg = pm2e_pin.assemble(mech, "reach")
    loads = Loads({"tip": np.array([0, 0, 0, 3.0, -1.0, 0])}, np.array([0.0, -G, 0.0]))
    q1, q2 = (cfg.q[j.idx_q] for j in mech.chains[0].joints)
    K_q_only, _ = closed_form(dict(a, m1=0.0, m2=0.0, mp=0.0), q1, q2, np.zeros(2))
    for given in (None, loads):
        K = stiffness(mech, cfg, "none", loads=given).K.values
        assert np.abs(K - K_q_only).max() < 1e-12 * np.abs(K_q_only).max()


def test_a_torque_on_a_spring_joint_is_its_rest_moved():
    """A given torque tau on a joint of stiffness k acts as its rest moved by tau / k (Eq. 2.27):
    the same equilibrium and K, for every variant (Mechanism I clamped at the pose)."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    joint = mech.chains[0].joints[1]
    k, rest = joint.role.stiffness, joint.role.rest
    tau = 0.8
    text = (MODELS / "mechanism_I.urdf").read_text()
    moved = text.replace(f'<pm2e:joint name="{joint.name}" role="passive_compliant" stiffness="{k!r}" rest="{rest!r}"',
                         f'<pm2e:joint name="{joint.name}" role="passive_compliant" stiffness="{k!r}" '
                         f'rest="{rest + tau / k!r}"')
    assert moved != text
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "mechanism_I.urdf"
        path.write_text(moved)
        shifted = pm2e_pin.load_mechanism(path)
        for loading in ("thesis", "exact"):
            for pose in ("I-a", "I-d"):
                cfg = pm2e_pin.assemble(mech, pose)
                a = stiffness(mech, cfg, loading, loads=Loads(torques={joint.name: tau}), hold="fixture")
                b = stiffness(shifted, pm2e_pin.assemble(shifted, pose), loading)
                assert scaled_error(mech, cfg, a.K, b.K) < 1e-12, (loading, pose)
                assert np.abs(a.wrench.values - b.wrench.values).max() < 1e-12 * np.abs(b.wrench.values).max()


def test_the_clamp_takes_the_end_effector_load():
    """hold="fixture": a dead wrench at the reference point of a clamped end-effector goes to the
    clamp and adds nothing to K (it does not turn with the body's reference point); the wrench the
    mechanism applies is unchanged."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    for pose in ("II-a", "II-f"):
        cfg = pm2e_pin.assemble(mech, pose)
        plain = stiffness(mech, cfg, "exact")
        held = stiffness(mech, cfg, "exact", loads=Loads({"ee": np.array([0.1, 0, 0.2, 3.0, -1.0, 2.0])}),
                         hold="fixture")
        assert scaled_error(mech, cfg, held.K, plain.K) < 1e-12
        assert np.abs(held.wrench.values - plain.wrench.values).max() < 1e-12
        assert held.hold == "fixture" and any("clamped" in n for n in held.notes)


def test_a_passive_mechanism_cannot_hold_a_load_at_a_pose():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(StiffnessError, match=r"no actuated joint, so it cannot hold the load at pose 'I-a'.*deflect"):
        stiffness(mech, pm2e_pin.assemble(mech, "I-a"), "exact", loads=Loads({"ee": np.array([0, 0, 0, 1.0, 0, 0])}))


def test_indeterminate_actuator_torques_are_decided_by_the_elastic_model_and_said_so():
    """The 1-DoF 3-RRR (3 actuators, overconstrained legs): the output names both."""
    mech = pm2e_pin.load_mechanism(MODELS / "rrr_1dof.urdf")
    result = stiffness(mech, pm2e_pin.assemble(mech, "home"), "exact",
                       loads=Loads({"ee": np.array([0, 0, 0.01, 0.1, 0, 0])}))
    assert any(n.startswith("redundant actuation (3 actuated joints for 1 degree of freedom)") for n in result.notes)
    assert any(n.startswith("overconstrained legs") for n in result.notes)
    # the elastic model's torques balance the load: each leg's actuated torque is nonzero
    assert all(abs(result.joint_torques[f"leg{i}_r1"]) > 1e-6 for i in (1, 2, 3))


def test_gravity_without_inertials_names_the_links(tmp_path):
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(LoadError, match=r"no moving link has an <inertial> \(mass\): leg1_link1, "):
        check_loads(mech, Loads(gravity=np.array([0.0, -G, 0.0])))
    heavy = pm2e_pin.load_mechanism(with_inertials(MODELS / "mechanism_I.urdf", tmp_path))
    check_loads(heavy, Loads(gravity=np.array([0.0, -G, 0.0])))


BAD = [
    (["--load", "fq=1"], r"^pm2e: error: --load: unknown wrench component 'fq' \(names: mz, fx, fy\)$"),
    (["--load", "fx=nan"], r"^pm2e: error: --load: 'nan' is not finite$"),
    (["--gravity", "0,0,-9.81"], r"^pm2e: error: --gravity: '0,0,-9.81' must be 2 numbers"),
    (["--torques", "nope=1"], r"^pm2e: error: --torques: unknown joint 'nope' \(names: shoulder, elbow\)$"),
    (["--torques", "shoulder=inf"], r"^pm2e: error: --torques: 'inf' is not finite$"),
    (["--ee1-load", "fx=1"], r"^pm2e: error: .*arm_2r.urdf: --ee1-load: needs a model with two end-effectors"),
]


@pytest.mark.parametrize("args, message", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_loads_are_one_line_and_exit_2(args, message):
    out = run("stiffness", MODELS / "arm_2r.urdf", *args, check=False)
    assert out.returncode == 2 and out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1
    assert re.match(message, out.stderr.strip()), out.stderr


def test_json_names_each_load_source_and_every_joint_torque():
    data = json.loads(run("stiffness", MODELS / "arm_2r.urdf", "--loading", "exact", "--gravity", "0,-9.81",
                          "--load", "fx=1.5,fy=-2", "--torques", "elbow=0.25", "--json").stdout)
    assert data["loads"] == {"wrenches": {"tip": {"mz": 0.0, "fx": 1.5, "fy": -2.0}}, "gravity": [0.0, -9.81],
                             "torques": {"elbow": 0.25}}  # as given: the planar components, the plane's gravity
    assert data["hold"] == "actuators"
    assert set(data["joint_torques"]) == {"shoulder", "elbow"}
    mech, a = arm()
    q1, q2 = data["joints"]["shoulder"], data["joints"]["elbow"]
    _, tau = closed_form(a, q1, q2, np.array([1.5, -2.0]))
    # each joint's total torque (the servo's and the given one): what statics demands
    assert abs(data["joint_torques"]["shoulder"] - tau[0]) < 1e-12 * abs(tau[0])
    assert abs(data["joint_torques"]["elbow"] - tau[1]) < 1e-12 * abs(tau[1])


@pytest.mark.parametrize("loading", ["exact", "thesis"])
def test_a_torque_given_on_a_servo_joint_takes_its_share_and_leaves_K(loading):
    """The servos hold the pose: a given torque on a held joint only changes what the servo adds
    (its set point), not the equilibrium, K or the joints' total torques."""
    mech, _ = arm()
    cfg = pm2e_pin.assemble(mech, "reach")
    base = Loads({"tip": np.array([0, 0, 0, 1.5, -2.0, 0])}, np.array([0.0, -G, 0.0]))
    a = stiffness(mech, cfg, loading, loads=base)
    b = stiffness(mech, cfg, loading, loads=Loads(base.wrenches, base.gravity, {"elbow": 0.25, "shoulder": -1.0}))
    assert np.abs(a.K.values - b.K.values).max() < 1e-12 * np.abs(a.K.values).max()
    for name in ("shoulder", "elbow"):
        assert abs(a.joint_torques[name] - b.joint_torques[name]) < 1e-12 * abs(a.joint_torques[name])


@pytest.mark.parametrize("hold", ["actuators", "fixture"])
def test_finite_differences_hold_the_pose_as_the_analysis_does(hold):
    """--finite-differences differentiates the same equilibrium: servos holding the settled pose,
    or the end-effector clamped (the 2R arm under its weight and payload)."""
    mech, _ = arm()
    cfg = pm2e_pin.assemble(mech, "low")
    loads = Loads(gravity=np.array([0.0, -G, 0.0]))
    K = stiffness(mech, cfg, "exact", loads=loads, hold=hold).K
    fd = pm2e_pin.stiffness_fd(mech, cfg, loads=loads, hold=hold)
    block = fd.values[np.ix_([fd.rows.index(a) for a in K.rows], [fd.cols.index(a) for a in K.rows])]
    assert np.abs(block - K.values).max() < 1e-7 * np.abs(K.values).max()
    other = stiffness(mech, cfg, "exact", loads=loads, hold="fixture" if hold == "actuators" else "actuators").K
    assert np.abs(other.values - K.values).max() > 1e-3 * np.abs(K.values).max()  # the two holds differ here


def test_thesis_with_loads_says_which_pose_it_keeps():
    mech = pm2e_pin.load_mechanism(MODELS / "rrr_1dof.urdf")
    cfg = pm2e_pin.assemble(mech, "low")
    loads = Loads({"ee": np.array([0, 0, 0.01, 0.5, -0.3, 0])})
    thesis = stiffness(mech, cfg, "thesis", loads=loads)
    exact = stiffness(mech, cfg, "exact", loads=loads)
    assert any("thesis keeps the pose's geometry" in n for n in thesis.notes)
    assert any(n.endswith("K is taken there") for n in exact.notes)
    assert np.allclose(thesis.configuration.reference_point("ee"), cfg.reference_point("ee"), atol=1e-15)
    assert not np.allclose(exact.configuration.reference_point("ee"), cfg.reference_point("ee"), atol=1e-6)


def test_loads_text_names_every_source_with_its_units_from_loads_or_their_description(ur10, mech_IV):
    """One line for ``pm2e stiffness``, ``deflect`` and ``map`` (which keeps ``Loads.describe()``)."""
    from pm2e_pin.statics.loads import HOLD_TEXT, loads_from_text, loads_text
    loads = loads_from_text(ur10, "fz=-20,mx=1.5", gravity="0,0,-9.81", torques="shoulder_pan_joint=2")
    text = loads_text(loads, "actuators")
    assert text == loads_text(loads.describe(), "actuators")
    assert text.startswith(f"{list(ur10.end_effectors)[0]}: mx=1.5 N m, fz=-20 N; gravity 0,0,-9.81 m/s^2; "
                           "torques shoulder_pan_joint=2 (N m; N on a prismatic joint); ")
    assert text.endswith(HOLD_TEXT["actuators"])
    two = loads_from_text(mech_IV, ee_loads=("fx=1", "fy=-0.5"))
    assert loads_text(two) == "ee1: fx=1 N; ee2: fy=-0.5 N"
    assert loads_text(Loads()) == loads_text({}) == "no external load"
