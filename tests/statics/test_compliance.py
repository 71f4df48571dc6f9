"""Compliance (statics/compliance.py): C = dx/dw with the end-effectors free, K on the freedoms."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS, ROOT

import pm2e_pin
from pm2e_pin.errors import StiffnessError
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.compliance import compliance
from pm2e_pin.statics.options import AnalysisOptions

GENERAL = ROOT / "tests" / "model" / "general"
FULL_MOBILITY = [("mechanism_I.urdf", "I-b"), ("griffis_duffy_6ups.urdf", "GD"), ("mechanism_II.urdf", "II-c"),
                 ("mechanism_IV.urdf", "IV-b"), ("pm2e_five_legs.urdf", "open"),
                 ("ur10.pm2e.xml", "loaded"), ("rrr_1dof.urdf", "low")]


@pytest.mark.parametrize("model,pose", FULL_MOBILITY)
def test_where_k_is_finite_c_is_its_inverse(model, pose):
    """C (free end-effectors held by the wrench that keeps them at the pose, a dead load) times the
    exact K (held end-effectors, body-fixed reference points) is the identity: the two routes are
    one model (measured: 1e-13 at most)."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfg = pm2e_pin.assemble(mech, pose)
    K = stiffness(mech, cfg, "exact").K.values
    C = compliance(mech, cfg, AnalysisOptions(loading="exact")).C.values
    assert np.abs(C @ K - np.eye(len(K))).max() < 1e-10, model


@pytest.mark.parametrize("model,pose", [("five_bar.urdf", "left"), ("delta.urdf", "offset")])
def test_an_end_effector_with_fewer_freedoms_has_a_compliance_of_their_rank(model, pose):
    """The five-bar's point and the Delta's platform translate only: C on all axes has the rank of
    their freedoms (2, 3), and on the declared directions it is the inverse of the declared K."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfg = pm2e_pin.assemble(mech, pose)
    for loading in ("exact", "none"):
        res = compliance(mech, cfg, AnalysisOptions(loading=loading))
        K = stiffness(mech, cfg, loading).K
        assert res.rank == len(K.rows), (model, loading)
        idx = [res.C.rows.index(a) for a in K.rows]
        assert np.abs(res.C.values[np.ix_(idx, idx)] @ K.values - np.eye(len(idx))).max() < 1e-10
        others = [i for i, a in enumerate(res.C.rows) if a not in K.rows]
        assert np.abs(res.C.values[others]).max() < 1e-12 * np.abs(res.C.values).max()  # no motion there
        F = res.freedoms.values  # the freedoms are in the declared directions, and K on them is C's inverse there
        assert np.abs(F[others]).max() < 1e-12
        Cf = np.linalg.pinv(F) @ res.C.values @ np.linalg.pinv(F).T
        assert np.abs(Cf @ res.K_freedoms.values - np.eye(res.rank)).max() < 1e-8


def test_a_motion_nothing_resists_is_refused_not_given_a_huge_number():
    """Mechanism I at I-a without its loading term: the springs' lines of action meet at a point, so
    the elastic part resists no rotation about it (the thesis's k_phi comes from the loading term):
    loading none has no bounded compliance, and says so."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    cfg = pm2e_pin.assemble(mech, "I-a")
    with pytest.raises(StiffnessError, match=r"the compliance \(none\) is not bounded"):
        compliance(mech, cfg, AnalysisOptions(loading="none"))
    assert compliance(mech, cfg, AnalysisOptions(loading="exact")).rank == 3


def test_a_tree_mechanism_has_the_compliance_of_the_same_mechanism_as_legs():
    """The five-bar written as a tree (a closure between its two distal links, the end-effector the
    first one's end) has the compliance of the bundled five-bar (legs closing on a point body)."""
    tree = pm2e_pin.load_mechanism(GENERAL / "five_bar_tree.urdf")
    legs = pm2e_pin.load_mechanism(MODELS / "five_bar.urdf")
    for pose in legs.poses:
        for loading in ("exact", "none"):
            a = compliance(tree, pm2e_pin.assemble(tree, pose), AnalysisOptions(loading=loading)).C.values
            b = compliance(legs, pm2e_pin.assemble(legs, pose), AnalysisOptions(loading=loading)).C.values
            assert np.abs(a - b).max() < 1e-12 * np.abs(b).max(), (pose, loading)


MJCF = ROOT / "tests" / "formats" / "mjcf"
#: pm2e-pin's own copies of MuJoCo Menagerie's 2F-85 gripper and Cassie leg, posed by their motors as
#: the issue's commands pose them (couplers locked; Cassie's motors locked at the keyframe's values)
IMPORTED = {
    "gripper": (MJCF / "gripper_2f85.xml", "right_pad,left_pad", ("right_coupler_joint", "left_coupler_joint"),
                {"right_driver_joint": 0.3, "left_driver_joint": 0.3}, 1),
    "cassie": (MJCF / "cassie_leg.xml", "foot", ("hip_roll", "hip_yaw", "hip_pitch", "knee", "foot"),
               {"hip_roll": 0.005, "hip_yaw": 0.0, "hip_pitch": 0.5, "knee": -1.2, "foot": -1.6}, 2),
}


def imported(name, moved: dict | None = None):
    """The model as the issue's command poses it (``moved``: other motor values)."""
    from pm2e_pin import formats
    from pm2e_pin.model.extension import JointRole
    from pm2e_pin.model.poses import Pose
    path, ees, locked, joints, rank = IMPORTED[name]
    joints = {**joints, **(moved or {})}
    roles = {n: JointRole(n, "locked", where="--lock") for n in locked}
    mech = formats.load_mechanism(path, joint_stiffness=roles, end_effector_link=ees)
    return mech, pm2e_pin.assemble(mech, Pose({}, None, joints)), rank


def settled_twists(mech, cfg, loads):
    """The end-effectors' placements at the equilibrium under ``loads`` (posed by the motors, nothing else
    holding them), as twists from ``cfg``'s: rotation vector, then the reference point's displacement."""
    at = compliance(mech, cfg, AnalysisOptions(loading="exact", loads=loads)).configuration
    out = []
    for n in mech.end_effectors:
        R = at.ee[n].rotation @ cfg.ee[n].rotation.T
        out += [pin.log3(R), at.reference_point(n) - cfg.reference_point(n)]
    return np.concatenate(out), at


@pytest.mark.parametrize("name", IMPORTED)
def test_an_imported_mechanism_has_the_compliance_of_its_loaded_equilibria(name):
    """The 2F-85's pads (a PM2E: spring links preloaded, drivers on a tendon servo and coupled) and Cassie's
    foot (shin and heel springs, two rods closing inside the leg): C (exact) is the central difference of the
    settled equilibrium under small wrenches on the end-effectors (every column), its rank is the mobility
    (1 and 2); where the preload is not zero (the gripper), ``none`` differs from it by the preload's term.
    Measured: 1e-9 relative to max |C| (gripper), 2e-10 (leg)."""
    mech, cfg, rank = imported(name)
    res = compliance(mech, cfg, AnalysisOptions(loading="exact"))
    C = res.C.values
    assert res.rank == rank
    base, at = settled_twists(mech, cfg, pm2e_pin.Loads())
    m = 6
    names = list(mech.end_effectors)
    worst = 0.0
    for col in range(len(C)):
        w = np.zeros(len(C))
        h = 1e-3 / max(np.abs(C[:, col]).max(), 1e-12) * 1e-3  # a millionth of the freedom's range
        w[col] = h
        plus = {n: w[m * i:m * i + m] for i, n in enumerate(names)}
        minus = {n: -w[m * i:m * i + m] for i, n in enumerate(names)}
        d = (settled_twists(mech, cfg, pm2e_pin.Loads(plus))[0] - settled_twists(mech, cfg, pm2e_pin.Loads(minus))[0])
        worst = max(worst, float(np.abs(d / (2 * h) - C[:, col]).max()))
    assert worst < 1e-8 * np.abs(C).max(), (name, worst)
    none = compliance(mech, cfg, AnalysisOptions(loading="none")).C.values
    moved = np.abs(none - C).max() / np.abs(C).max()
    if name == "gripper":  # the spring links' preload turns the twists (measured: 1.2e-4 of max |C|)
        assert 1e-5 < moved < 1e-3, moved
    else:  # the springs settle to rest with the foot free: nothing is loaded
        assert moved < 1e-9, moved



def test_a_locked_joint_on_its_limit_is_said_with_its_reaction():
    """The gripper's couplers, locked, rest on their upper limit (0 rad), pushed there by the spring links'
    preload: the note names each with the lock's reaction, negative (what an upper limit can supply)."""
    mech, cfg, _ = imported("gripper")
    notes = [n for n in compliance(mech, cfg, AnalysisOptions(loading="exact")).notes if "limit" in n]
    assert len(notes) == 2
    for name, note in zip(("left_coupler_joint", "right_coupler_joint"), notes):
        assert note.startswith(f"joint '{name}' (locked) rests on its upper limit 0 rad, the lock's reaction -")
        assert note.endswith("the limit alone would hold it there")


@pytest.mark.parametrize("moved", [{}, {"hip_pitch": 0.6, "knee": -1.05, "hip_roll": 0.05}])
def test_the_legs_compliance_is_the_springs_through_the_kinematics(moved):
    """An independent computation of Cassie's foot compliance: with the motors locked and nothing on the
    foot, the springs settle at rest, and the foot's placement is a function x(s) of the two spring joints
    s = (shin, heel_spring) alone, by the rigid kinematics (the closures solved by assembly). The energy is
    1/2 k_shin shin^2 + 1/2 k_heel (heel - rest)^2, so C = J K_s^-1 J^T with J = dx/ds by central
    differences of the assembly, no elastic model involved; at two poses of the motors (the idle spin of the
    achilles rod is held by a joint chosen at each)."""
    from pm2e_pin.model.poses import Pose
    mech, cfg, _ = imported("cassie", moved)
    res = compliance(mech, cfg, AnalysisOptions(loading="none"))
    at = res.configuration
    springs = [mech.joint(n) for n in ("shin", "heel_spring")]
    motors = {**IMPORTED["cassie"][3], **moved}
    base = {j.name: float(at.q[j.idx_q]) for j in springs}
    assert [base[j.name] for j in springs] == pytest.approx([j.role.rest for j in springs], abs=1e-9)

    def foot(values):
        c = pm2e_pin.assemble(mech, Pose({}, None, {**motors, **values}), start=at)
        return c.ee["foot"], c.reference_point("foot")

    h = 1e-6
    J = np.zeros((6, 2))
    for i, j in enumerate(springs):
        (Mp, pp), (Mm, pm) = (foot({**base, j.name: base[j.name] + s * h}) for s in (1, -1))
        J[:3, i] = pin.log3(Mp.rotation @ Mm.rotation.T) / (2 * h)
        J[3:, i] = (pp - pm) / (2 * h)
    C = J @ np.diag([1 / j.role.stiffness for j in springs]) @ J.T
    assert np.abs(res.C.values - C).max() < 1e-8 * np.abs(C).max()  # measured: 5e-10 (the differences)


def test_an_onshape_to_robot_four_bar_has_the_compliance_of_its_energy():
    """The four-bar as onshape-to-robot writes it to MJCF (the revolute loop as two connects between the
    closing sites, the end-effector a site on the coupler), posed by its motor where it is drawn: the servo and
    the rocker's spring settle. Independently of the elastic model: with the crank
    angle t, the rocker angle psi(t) and the tip's placement x(t) by the assembly alone, the energy is
    V = 1/2 k_c (t - t0)^2 + 1/2 k_r (psi - psi0)^2, the equilibrium V'(t) = 0 and C = x' x'^T / V''(t)
    (derivatives by central differences of the assembly; measured: 1.5e-8 of max |C|). The servo and the spring
    fight (preloaded): ``none`` leaves out 4.9 % of C."""
    from pm2e_pin import formats
    from pm2e_pin.model.poses import Pose
    mech = formats.load_mechanism(MJCF / "onshape_fourbar.xml", end_effector_link="tip")
    crank, rocker = mech.joint("crank"), mech.joint("rocker")
    drawn = pm2e_pin.assemble(mech, "home")
    cfg = pm2e_pin.assemble(mech, Pose({}, None, {"crank": float(drawn.q[crank.idx_q])}))  # posed by its motor
    res = compliance(mech, cfg, AnalysisOptions(loading="exact"))
    assert res.rank == 1 and any("the springs settled" in n for n in res.notes)
    t0, (kc, kr, psi0) = float(cfg.q[crank.idx_q]), (crank.role.stiffness, rocker.role.stiffness, rocker.role.rest)
    at = res.configuration

    def state(t):
        c = pm2e_pin.assemble(mech, Pose({}, None, {"crank": t}), start=at)
        return float(c.q[rocker.idx_q]), c.ee["tip"], c.reference_point("tip")

    t, h = float(at.q[crank.idx_q]), 1e-4
    (psi_m, Mm, pm), (psi, M, p), (psi_p, Mp, pp) = (state(t + s * h) for s in (-1, 0, 1))
    d_psi, dd_psi = (psi_p - psi_m) / (2 * h), (psi_p - 2 * psi + psi_m) / h ** 2
    assert abs(kc * (t - t0) + kr * (psi - psi0) * d_psi) < 1e-7 * kc  # V'(t) = 0: pm2e's settled pose
    x1 = np.concatenate((pin.log3(Mp.rotation @ Mm.rotation.T), pp - pm)) / (2 * h)
    V2 = kc + kr * d_psi ** 2 + kr * (psi - psi0) * dd_psi
    C = np.outer(x1, x1) / V2
    assert np.abs(res.C.values - C).max() < 1e-6 * np.abs(C).max()
    none = compliance(mech, cfg, AnalysisOptions(loading="none")).C.values
    assert 0.03 < np.abs(none - C).max() / np.abs(C).max() < 0.07
