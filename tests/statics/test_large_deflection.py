"""Large deflections (statics/large_deflection.py, ``pm2e deflect``)."""
from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import MODELS
from support import run

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.large_deflection import deflect
from pm2e_pin.statics.loads import Loads


def mechanism_I_springs(mech):
    """Base pivots B_i, platform attachments a_i (platform frame), stiffness and free length of
    each leg's spring, read from the model file."""
    model = mech.model
    legs = []
    for i in (1, 2, 3):
        B = model.jointPlacements[model.getJointId(f"leg{i}_r1")].translation[:2]
        a = model.frames[model.getFrameId(f"platform_a{i}")].placement.translation[:2]
        role = next(j.role for c in mech.chains for j in c.joints if j.name == f"leg{i}_p")
        legs.append((B, a, role.stiffness, role.rest))
    return legs


def spring_energy_derivatives(legs, theta, p):
    """Gradient and Hessian of V = sum k_i (rho_i - rho0_i)^2 / 2 in x = (theta, p_x, p_y).

    Every leg of Mechanism I is a two-force member (revolutes at both ends): its only load is the
    spring force along it. rho_i = |p + R(theta) a_i - B_i|, so with r_i = R a_i, n_i = d
    rho_i / dx = (u_i . E r_i, u_i) (u_i the leg's unit vector, E the quarter turn) and
    d2 rho_i / dx2 = (D^T (I - u u^T) D) / rho_i + u_i . d2 A_i / dx2, D = [E r_i, I] = dA_i / dx and
    d2 A_i / dtheta2 = -r_i. Then dV = sum k e_i n_i and d2V = sum k (n_i n_i^T + e_i d2 rho_i),
    e_i = rho_i - rho0_i. In the package's coordinates (rotation and the reference point p) a
    dead wrench w holds the platform where dV = w, and K = d2V: a constant force at the
    reference point has no second derivative.
    """
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s], [s, c]])
    E = np.array([[0.0, -1.0], [1.0, 0.0]])
    grad, hess = np.zeros(3), np.zeros((3, 3))
    for B, a, k, rho0 in legs:
        r = R @ a
        d = p + r - B
        rho = np.linalg.norm(d)
        u = d / rho
        D = np.column_stack((E @ r, np.eye(2)))
        n = u @ D
        d2 = D.T @ (np.eye(2) - np.outer(u, u)) @ D / rho
        d2[0, 0] += u @ (-r)
        e = rho - rho0
        grad += k * e * n
        hess += k * (np.outer(n, n) + e * d2)
    return grad, hess


@pytest.mark.parametrize("pose, load", [("I-a", (0.0, 0.5, -0.3)), ("I-d", (0.004, -0.4, 0.2)),
                                        ("I-g", (-0.003, 0.3, 0.6))])
def test_a_spring_loaded_mechanism_I_holding_an_external_force(pose, load):
    """The deflected equilibrium satisfies the two-force-member statics dV = w_hold + w_load, and
    K there is d2V (derived in spring_energy_derivatives)."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    legs = mechanism_I_springs(mech)
    cfg = pm2e_pin.assemble(mech, pose)
    w = np.array([0, 0, load[0], load[1], load[2], 0.0])
    d = deflect(mech, cfg, Loads({"ee": w}), steps=5)
    theta0 = float(np.arctan2(cfg.ee["ee"].rotation[1, 0], cfg.ee["ee"].rotation[0, 0]))
    grad0, _ = spring_energy_derivatives(legs, theta0, cfg.reference_point("ee")[:2])
    hold = d.holding["ee"][[2, 3, 4]]
    assert np.abs(grad0 - hold).max() < 1e-12 * np.abs(grad0).max()  # the wrench that held the start pose
    M = d.configuration.ee["ee"]
    theta = float(np.arctan2(M.rotation[1, 0], M.rotation[0, 0]))
    grad, hess = spring_energy_derivatives(legs, theta, d.configuration.reference_point("ee")[:2])
    assert np.abs(grad - (hold + w[[2, 3, 4]])).max() < 1e-12 * np.abs(grad).max()
    assert np.abs(d.stiffness.K.values - hess).max() < 1e-13 * np.abs(hess).max()  # measured: 4e-16
    assert d.displacement.as_dict()["rz"] == pytest.approx(theta - theta0, abs=1e-15)


def test_a_zero_load_leaves_the_mechanism_at_the_pose():
    for name, pose, loads in (("mechanism_I.urdf", "I-d", Loads({"ee": np.zeros(6)})),
                              ("mechanism_II.urdf", "II-c", Loads({"ee": np.zeros(6)})),
                              ("mechanism_IV.urdf", "IV-b", Loads({"ee1": np.zeros(6), "ee2": np.zeros(6)}))):
        mech = pm2e_pin.load_mechanism(MODELS / name)
        cfg = pm2e_pin.assemble(mech, pose)
        d = deflect(mech, cfg, loads, steps=2)
        assert np.abs(d.displacement.values).max() < 1e-12, name
        K0 = stiffness(mech, cfg, "exact")
        assert np.abs(d.stiffness.K.values - K0.K.values).max() < 1e-12 * np.abs(K0.K.values).max(), name  # 3e-15


def convergence(mech, cfg, w: dict, scales=(1.0, 0.5, 0.25)) -> list:
    """|dx(s w) - K^-1 s w| / |K^-1 s w| for each scale s: O(s) for a second-order agreement."""
    K = stiffness(mech, cfg, "exact").K.values
    rows = [2, 3, 4] if mech.planar else list(range(6))
    batched = np.concatenate([w[e][rows] for e in mech.end_effectors])
    linear = np.linalg.solve(K, batched)
    out = []
    for s in scales:
        d = deflect(mech, cfg, Loads({e: s * v for e, v in w.items()}), steps=1)
        out.append(np.abs(d.displacement.values - s * linear).max() / np.abs(s * linear).max())
    return out


CONVERGENCE = [
    ("mechanism_I.urdf", "I-a", {"ee": np.array([0, 0, 0.002, 0.2, -0.1, 0])}),
    ("mechanism_II.urdf", "II-c", {"ee": np.array([0.001, -0.002, 0.003, 0.2, 0.1, -0.3])}),
    ("mechanism_IV.urdf", "IV-b", {"ee1": np.array([0, 0, 1e-4, 0.01, 0.005, 0]),
                                   "ee2": np.array([0, 0, -1e-4, -0.01, 0.002, 0])}),
]


@pytest.mark.parametrize("model, pose, w", CONVERGENCE, ids=[m for m, _, _ in CONVERGENCE])
def test_as_the_load_goes_to_zero_the_deflection_is_K_inverse_w_to_second_order(model, pose, w):
    """Halving the load halves the relative difference from the linear deflection (the absolute
    one falls by 4): a ratio of 2 within 10 % (measured: 2.01 to 2.11)."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    errors = convergence(mech, pm2e_pin.assemble(mech, pose), w)
    assert errors[0] < 0.05, errors
    for coarse, fine in zip(errors, errors[1:]):
        assert 1.9 < coarse / fine < 2.2, errors


def test_increments_reach_the_same_equilibrium():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    cfg = pm2e_pin.assemble(mech, "II-c")
    loads = Loads({"ee": np.array([0.0, 0.0, 0.02, 1.0, 0.5, -1.0])})
    one, ten = deflect(mech, cfg, loads, steps=1), deflect(mech, cfg, loads, steps=10)
    assert len(ten.increments) == 10 and [i.fraction for i in ten.increments][-1] == 1.0
    assert np.abs(one.displacement.values - ten.displacement.values).max() < 1e-12
    assert ten.residual < 1e-12


def test_an_increment_that_does_not_converge_is_named():
    """Newton is retried in up to 32 sub-steps of the increment before the error."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    with pytest.raises(StiffnessError, match=r"increment 1 of 1: the equilibrium does not converge .*limit point"):
        deflect(mech, pm2e_pin.assemble(mech, "II-a"), Loads({"ee": np.array([0, 0, 20.0, 0, 0, 0])}), steps=1)


def test_a_load_past_the_joint_limits_is_named():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(StiffnessError, match=r"increment 6 of 10: the equilibrium puts joint 'leg1_p' at 0.30\d+ m, "
                       r"outside its limits \[0.04, 0.3\]"):
        deflect(mech, pm2e_pin.assemble(mech, "I-a"), Loads({"ee": np.array([0, 0, 0, 50.0, 0, 0])}), steps=10)


def test_cli_json():
    out = run("deflect", MODELS / "mechanism_IV.urdf", "--pose", "IV-b", "--ee1-load", "fx=0.1,mz=0.001",
              "--ee2-load", "fy=-0.05", "--steps", "3", "--json")
    data = json.loads(out.stdout)
    for key in ("pose", "joints", "displacement", "axes", "K", "wrench", "loads", "increments", "residual"):
        assert key in data, key
    assert set(data["pose"]) == {"ee1", "ee2"}
    assert list(data["displacement"]) == data["axes"] and data["axes"][0].startswith("e1.")
    zero = dict.fromkeys(("mx", "my", "mz", "fx", "fy", "fz"), 0.0)
    assert data["loads"] == {"wrenches": {"ee1": {**zero, "mz": 0.001, "fx": 0.1}, "ee2": {**zero, "fy": -0.05}}}
    assert [i["fraction"] for i in data["increments"]] == pytest.approx([1 / 3, 2 / 3, 1.0])
    assert data["start"]["pose_name"] == "IV-b" and data["residual"] < 1e-12
    same = json.loads(run("stiffness", MODELS / "mechanism_IV.urdf", "--pose", "IV-b", "--json").stdout)
    assert set(data["joints"]) == set(same["joints"])


def test_cli_error_for_a_load_it_cannot_reach():
    out = run("deflect", MODELS / "mechanism_II.urdf", "--load", "mz=20", "--steps", "1", check=False)
    assert out.returncode == 2 and out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1
    assert "mechanism_II.urdf: increment 1 of 1: the equilibrium does not converge" in out.stderr


def test_an_unstable_equilibrium_reached_is_not_returned_as_the_deflection():
    """The 2R arm under a weight it cannot hold: in 10 increments load control jumps onto the
    folded saddle (the symmetric part of K indefinite); deflect applies the load again in 40 and
    reaches the stable hanging pose, and says so."""
    mech = pm2e_pin.load_mechanism(MODELS / "arm_2r.urdf")
    d = deflect(mech, pm2e_pin.assemble(mech, "reach"), Loads(gravity=[0.0, -2e5, 0.0]), steps=10)
    shoulder, elbow = (d.configuration.q[j.idx_q] for j in mech.chains[0].joints)
    assert len(d.increments) == 40 and abs(shoulder + np.pi / 2) < 0.01 and abs(elbow) < 0.01
    assert any("was applied again in 40" in n for n in d.stiffness.notes)
    assert np.linalg.eigvalsh((d.stiffness.K.values + d.stiffness.K.values.T) / 2).min() > 0


def test_an_unstable_start_is_said():
    mech = pm2e_pin.load_mechanism(MODELS / "griffis_duffy_6ups.urdf")
    d = deflect(mech, pm2e_pin.assemble(mech, "GD"), Loads({"ee": [0, 0, 0, 0, 0, 1.0]}), steps=2)
    assert any(n.startswith("the start pose is an unstable equilibrium") for n in d.stiffness.notes)


@pytest.mark.parametrize("steps", [0, -1, 1.5, True, 10_001])
def test_steps_are_a_whole_number_from_1_to_10000(steps):
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(StiffnessError, match="is not a whole number of increments from 1 to 10000"):
        deflect(mech, pm2e_pin.assemble(mech, "I-a"), Loads({"ee": [0, 0, 0, 0.1, 0, 0]}), steps=steps)
    assert deflect(mech, pm2e_pin.assemble(mech, "I-a"), Loads({"ee": [0, 0, 0, 0.1, 0, 0]}),
                   steps=np.int64(2)).increments[-1].fraction == 1.0


@pytest.mark.parametrize("option", [["--hold", "fixture"], ["--frame", "world"]])
def test_deflect_takes_no_option_it_would_ignore(option):
    out = run("deflect", MODELS / "mechanism_I.urdf", "--load", "fx=0.1", *option, check=False)
    assert out.returncode == 2 and f"unrecognized arguments: {' '.join(option)}" in out.stderr
