"""``exact``: the tangent stiffness of the elastic model (statics/elastic.py, equilibrium.py, tangent.py).

What is proven here about it, over the bundled models:
- where a mechanism has no structural element it is the rigid legs' exact derivative of Eq. 2.43;
- it equals central finite differences of the elastic equilibrium, solved by a separate route
  (first-order Newton steps, no second-order term of the closed form), with structural compliance;
- it does not depend on the twists of restriction (the elastic model does not use them);
- the symmetry law: K - K^T = [[ [m]x, 0 ], [0, 0]] per end-effector (m the moment about its
  reference point of the conservative wrench on it), its translational and mixed blocks symmetric,
  at 20 poses of every bundled model with gravity, joint torques and an end-effector load on;
- as the structure becomes rigid, its stiffness along the mechanism's motions tends to that of the
  rigid model, linearly in the compliance.
"""
from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import MODELS
from support import MECH_I_POSES, scaled_error, with_inertials

import pm2e_pin
from pm2e_pin.errors import PoseError, SingularityError
from pm2e_pin.kinematics.assembly import with_kinematics
from pm2e_pin.kinematics.jacobians import mobility
from pm2e_pin.kinematics.screws import skew, twists_at
from pm2e_pin.labelled import analysis_rows
from pm2e_pin.model.poses import Pose, displaced
from pm2e_pin.statics.cartesian import stiffness
from pm2e_pin.statics.finite_difference import elastic_stiffness_fd
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.pm2e import graph_stiffness
from pm2e_pin.statics.pm2e_jacobian import analysis_point
from pm2e_pin.statics.options import AnalysisOptions


def full(result):
    """The result on all axes (a declared-directions result keeps it as ``full``)."""
    return getattr(result, "full", result)


# ----------------------------------------------------------------------------- rigid legs


RIGID = [("mechanism_I.urdf", MECH_I_POSES), ("griffis_duffy_3rpr.urdf", ["GD"]), ("griffis_duffy_6ups.urdf", ["GD"]),
         ("ur10.pm2e.xml", ["ready", "loaded"]), ("mechanism_III.urdf", ["III-a", "III-b", "III-c", "III-d", "III-e"]),
         ("pm2e_five_legs.urdf", ["home", "open", "twist"])]


@pytest.mark.parametrize("model, poses", RIGID, ids=[m for m, _ in RIGID])
def test_without_structure_exact_is_the_rigid_legs_derivative_of_eq_2_43(model, poses):
    """No element: the elastic model is the rigid legs with their joint springs, its equilibrium the
    rigid assembly, and its tangent the derivative of Eq. 2.43 with the reference point fixed on the
    body (the graph route's exact rule), to round-off."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    for pose in poses:
        cfg = pm2e_pin.assemble(mech, pose)
        elastic = stiffness(mech, cfg, "exact").K
        rigid = graph_stiffness(mech, cfg, AnalysisOptions(loading="exact", structural=False)).K
        assert scaled_error(mech, cfg, elastic, rigid) < 2e-12, pose


# ----------------------------------------------------------------------------- finite differences


FD_CASES = [("mechanism_II.urdf", ["II-a", "II-b", "II-c", "II-d", "II-e", "II-f"]),
            ("rrr_1dof.urdf", ["home", "low", "high"]), ("mechanism_IV.urdf", ["IV-a", "IV-e"]),
            ("three_rps.urdf", ["home", "tilted"]), ("delta.urdf", ["home", "offset"]),
            ("pm2e_five_legs.urdf", ["home", "open", "twist"])]


@pytest.mark.parametrize("model, poses", FD_CASES, ids=[m for m, _ in FD_CASES])
def test_exact_equals_finite_differences_of_the_elastic_equilibrium(model, poses):
    """With structural compliance on where the model has it (measured: 5e-11 to 2e-8, scaled
    relative error; the largest, the five-legged PM2E at 'open')."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    for pose in poses:
        cfg = pm2e_pin.assemble(mech, pose)
        K = full(stiffness(mech, cfg, "exact")).K
        assert scaled_error(mech, cfg, K, elastic_stiffness_fd(mech, cfg)) < 5e-8, pose


def test_the_weights_of_the_elastic_model_are_pinocchios_generalized_gravity(tmp_path):
    """The elastic model computes each link's weight as a wrench on what the coordinates above it
    move; on the rigid state, with no closure wrench, the torque on each joint, -t_k . Lambda_k, is
    Pinocchio's computeGeneralizedGravity for that joint (its subtree in the URDF tree):
    g = dV/dq = -sum w . t, to round-off."""
    import pinocchio as pin

    from pm2e_pin.statics.elastic import elastic_model, rest_array, rest_values, rigid_states
    from pm2e_pin.statics.equilibrium import evaluate, problem
    from pm2e_pin.statics.newton import Equilibrium, Solution
    gravity = np.array([0.0, 0.0, -9.81])
    for name, pose in (("mechanism_II.urdf", "II-c"), ("mechanism_IV.urdf", "IV-b"), ("delta.urdf", "offset")):
        mech = pm2e_pin.load_mechanism(with_inertials(MODELS / name, tmp_path))
        cfg = pm2e_pin.assemble(mech, pose)
        em = elastic_model(mech)
        pb = problem(em)
        rest = rest_array(em, [rest_values(mech, cfg)])
        loads = Loads(gravity=gravity)
        ev = evaluate(pb, rigid_states(em, [cfg]), rest, loads, cfg.reference_local, pin.Data(mech.model))
        eq = Equilibrium(em, pb, Solution(ev.state, ev, np.zeros(1), np.zeros(1)), rest, loads, cfg.reference_local)
        model = pin.Model(mech.model)
        model.gravity = pin.Motion(gravity, np.zeros(3))
        g = pin.computeGeneralizedGravity(model, model.createData(), cfg.q)
        torques = eq.joint_torques()[0]  # -t_k . Lambda_k of every joint
        worst = max(abs(torques[j.name] - g[j.idx_v]) for c in mech.chains for j in c.joints)
        assert worst < 1e-15 * np.abs(g).max(), name  # measured: 3e-17


def test_exact_with_gravity_equals_finite_differences(tmp_path):
    """Gravity on every link: the weights' terms of the closed form (a link's weight turning with
    every coordinate upstream of it) against the finite differences of the weighted equilibrium."""
    loads = Loads(gravity=np.array([0.0, 0.0, -9.81]))
    for name, pose in (("mechanism_II.urdf", "II-c"), ("mechanism_IV.urdf", "IV-b")):
        mech = pm2e_pin.load_mechanism(with_inertials(MODELS / name, tmp_path))
        cfg = pm2e_pin.assemble(mech, pose)
        K = stiffness(mech, cfg, "exact", loads=loads, hold="fixture").K
        assert scaled_error(mech, cfg, K, elastic_stiffness_fd(mech, cfg, AnalysisOptions(loads=loads))) < 1e-6, name


# ----------------------------------------------------------------------------- twists of restriction


def without_restrictions(path, folder):
    out = folder / path.name
    out.write_text(re.sub(r"\s*<pm2e:restriction [^>]*/>", "", path.read_text()))
    return out


def with_mechanism_II_restrictions(path, folder):
    """Mechanism IV with its legs 1 and 3 (Mechanism II legs) given Mechanism II's stated twists of
    restriction (Eqs. 2.53-2.55: out of the leg's plane), as the issue measured."""
    out = folder / path.name
    twists = "0 0 0 0 1.0 0; 0 0 1.0 0 0 0; 1.0 0 0 0 0 0"
    rows = {"leg1": twists, "leg3": twists}
    extra = "".join(f'\n  <pm2e:restriction chain="{c}" twists="{t}"/>' for c, t in rows.items())
    out.write_text(path.read_text().replace("</robot>", extra + "\n</robot>"))
    return out


def test_exact_does_not_depend_on_the_twists_of_restriction(tmp_path):
    stated = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    default = pm2e_pin.load_mechanism(without_restrictions(MODELS / "mechanism_II.urdf", tmp_path))
    assert stated.restrictions and not default.restrictions
    for pose in stated.poses:
        a = stiffness(stated, pm2e_pin.assemble(stated, pose), "exact").K
        b = stiffness(default, pm2e_pin.assemble(default, pose), "exact").K
        assert scaled_error(stated, pm2e_pin.assemble(stated, pose), a, b) < 1e-12, pose
    plain = pm2e_pin.load_mechanism(MODELS / "mechanism_IV.urdf")
    given = pm2e_pin.load_mechanism(with_mechanism_II_restrictions(MODELS / "mechanism_IV.urdf", tmp_path))
    assert set(given.restrictions) == {"leg1", "leg3"}
    for pose in ("IV-a", "IV-e"):
        cfg = pm2e_pin.assemble(plain, pose)
        a, b = stiffness(plain, cfg, "exact").K, stiffness(given, pm2e_pin.assemble(given, pose), "exact").K
        assert scaled_error(plain, cfg, a, b) < 1e-12, pose


# ----------------------------------------------------------------------------- the symmetry law


def poses_along_the_motions(mech, pose: str, n: int, seed: int) -> list:
    """``n`` poses near a named pose, the end-effectors displaced along the motions the mechanism
    permits there (a lower-mobility mechanism cannot be assembled elsewhere), assembled."""
    rng = np.random.default_rng(seed)
    cfg0 = pm2e_pin.assemble(mech, pose)
    basis = mobility(mech, cfg0).twists
    rows = analysis_rows(mech.planar)
    dim = len(rows)
    size = max(np.ptp([cfg0.reference_point(e) for e in mech.end_effectors], axis=0).max(), 0.1)
    out = []
    for _ in range(4 * n):
        t = basis @ rng.normal(size=basis.shape[1])
        scale = np.array([1.0 if r < 3 else 1.0 / size for r in rows] * len(mech.end_effectors))
        t *= 0.04 / np.abs(t * scale).max()
        placements = {}
        for k, ee in enumerate(mech.end_effectors):
            t6 = np.zeros(6)
            t6[rows] = t[k * dim:(k + 1) * dim]
            r = cfg0.reference_point(ee)
            placements[ee] = displaced(cfg0.ee[ee], twists_at(t6, r), r)
        try:
            out.append(pm2e_pin.assemble(mech, Pose(placements), start=cfg0))
        except (PoseError, SingularityError):
            continue
        if len(out) == n:
            return out
    # a lower-mobility mechanism (3-RPS, Delta): its displaced placements are not reachable at
    # finite size; pose it by its actuated joints instead (forward kinematics)
    actuated = [j for c in mech.chains for j in c.joints if j.role and j.role.role == "actuated"]
    while len(out) < n and actuated:
        joints = {j.name: cfg0.q[j.idx_q] + (0.02 if j.kind == "prismatic" else 0.1) * rng.uniform(-1, 1)
                  for j in actuated}
        try:
            out.append(pm2e_pin.assemble(mech, Pose({}, None, joints), start=cfg0))
        except (PoseError, SingularityError):
            continue
    return out


def ee_weights(mech, cfg, gravity) -> dict:
    """Each end-effector body's weight as a wrench [m; f] about its reference point (world axes)."""
    out = {}
    for name, ee in mech.end_effectors.items():
        body = mech.body_of_ee(ee)
        w = np.zeros(6)
        if body is not None and not body.is_base:
            inertia = mech.model.inertias[body.joint_id]
            c = cfg.data.oMi[body.joint_id].act(inertia.lever)
            f = inertia.mass * gravity
            w = np.concatenate((np.cross(c - cfg.reference_point(name), f), f))
        out[name] = w
    return out


BUNDLED = sorted(p.name for p in MODELS.glob("*.urdf")) + ["ur10.pm2e.xml"]


def symmetry_defect(model: str, folder, hold: str = "fixture") -> float:
    """max |K - K^T - [[ [m]x, 0 ], [0, 0]]| / max |K| over 20 poses of a bundled model with every
    load source on, the pose held by ``hold`` (see the test below)."""
    src = MODELS / model
    mech = pm2e_pin.load_mechanism(with_inertials(src, folder) if src.suffix == ".urdf" else src)
    g = np.array([0.0, -9.81, 0.0]) if mech.planar else np.array([0.0, 0.0, -9.81])
    loads = Loads({ee: np.array([0.01, -0.02, 0.03, 0.5, -0.3, 0.2]) * (mech.planar is False or
                                                                       np.array([0, 0, 1, 1, 1, 0]))
                   for ee in mech.end_effectors},
                  g if mech.model.nv and any(mech.model.inertias[j].mass > 0 for j in range(1, mech.model.njoints))
                  else None,
                  {c.joints[0].name: 0.05 for c in mech.chains})
    cfgs = poses_along_the_motions(mech, mech.home_pose, 20, seed=7)
    assert len(cfgs) == 20
    dim = len(analysis_rows(mech.planar))
    worst = 0.0
    for cfg in cfgs:
        result = full(stiffness(mech, cfg, "exact", loads=loads, hold=hold))
        K, at = result.K.values, with_kinematics(mech, result.configuration)  # a result keeps no Data
        weights = ee_weights(mech, at, loads.gravity if loads.gravity is not None else np.zeros(3))
        expected = np.zeros_like(K)
        for k, ee in enumerate(mech.end_effectors):
            if not mech.planar:
                w = result.wrench.values[k * dim:(k + 1) * dim] + weights[ee]
                expected[k * dim:k * dim + 3, k * dim:k * dim + 3] = skew(w[:3])
        worst = max(worst, float(np.abs(K - K.T - expected).max() / np.abs(K).max()))
    return worst


def has_actuators(model: str) -> bool:
    mech = pm2e_pin.load_mechanism(MODELS / model)
    return any(j.role.role == "actuated" for c in mech.chains for j in c.joints)


SYMMETRY = [(m, "fixture") for m in BUNDLED] + [(m, "actuators") for m in BUNDLED if has_actuators(m)]


@pytest.mark.parametrize("model, hold", SYMMETRY, ids=[f"{m}-{h}" for m, h in SYMMETRY])
def test_the_symmetry_law_of_exact_with_every_load_source_on(model, hold, tmp_path):
    """K = -dW/dx of a conservative wrench field (springs, elastic structure, weights, dead forces)
    in the package's twist coordinates (x = [phi; p] of the body-fixed reference point, W about it,
    world axes): with Pi(x) its potential and J_l = I + [phi]x / 2 + ... the left Jacobian of SO(3),
    dPi = -W . (J_l dphi, dp), so the (symmetric) Hessian of Pi is K - [[ [m]x / 2, 0 ], [0, 0]]
    and K - K^T = [[ [m]x, 0 ], [0, 0]]: only the rotational block of an end-effector, by the moment
    m of the wrench on it about its reference point; every other block (translations, mixed, and
    between two end-effectors) symmetric. A planar K is symmetric.

    Sources on: gravity on every link, a torque on each chain's first joint, and a wrench on each
    end-effector; the end-effectors clamped at the pose (the wrenches on them go to the clamp, and
    a dead load at the reference point adds nothing to K) or, for a mechanism with actuators, the
    pose held by them and the end-effectors settled under their loads. 20 poses along the
    permitted motions (measured: 1e-16 to 7e-14 of max |K|)."""
    assert symmetry_defect(model, tmp_path, hold) < 1e-12


# ----------------------------------------------------------------------------- the rigid limit


def stiffened(path, folder, s: float):
    """A copy of a model with every structural element ``s`` times stiffer (beams' E and G, a
    cross flexure's E, which its structural compliance uses, not its G, which gives its kinematic
    stiffness about the joint axis; compliance matrices divided by ``s``)."""
    def scale(match, names):
        return re.sub(rf'\b({names})="([^"]+)"', lambda m: f'{m.group(1)}="{float(m.group(2)) * s!r}"', match.group(0))
    text = path.read_text()
    text = re.sub(r"<pm2e:beam [^>]*>", lambda m: scale(m, "E|G"), text)
    text = re.sub(r"<pm2e:cross_flexure [^>]*>", lambda m: scale(m, "E"), text)
    text = re.sub(r'(<pm2e:compliance [^>]*values=")([^"]+)"',
                  lambda m: m.group(1) + " ".join(repr(float(v) / s) for v in m.group(2).split()) + '"', text)
    out = folder / f"{s:g}_{path.name}"
    out.write_text(text)
    return out


LIMIT = [("mechanism_II.urdf", "II-c"), ("rrr_1dof.urdf", "low"), ("mechanism_IV.urdf", "IV-b"),
         ("three_rps.urdf", "tilted")]


def rigid_limit_errors(model: str, pose: str, folder, factors) -> list[float]:
    """|T^T K_s T - T^T K_rigid T| / max |T^T K_rigid T| for each stiffness factor s of the
    structure, T the twists the rigid chains permit (at the analysis point)."""
    mech = pm2e_pin.load_mechanism(MODELS / model)
    cfg = pm2e_pin.assemble(mech, pose)
    T = mobility(mech, cfg).twists
    if not mech.planar:
        point = analysis_point(mech, cfg)
        T = np.vstack([twists_at(T[6 * k:6 * k + 6], point) for k in range(len(mech.end_effectors))])
    rigid = T.T @ graph_stiffness(mech, cfg, AnalysisOptions(loading="exact", structural=False)).K.values @ T
    errors = []
    for s in factors:
        stiff = pm2e_pin.load_mechanism(stiffened(MODELS / model, folder, s))
        K = full(stiffness(stiff, pm2e_pin.assemble(stiff, pose), "exact")).K.values
        errors.append(float(np.abs(T.T @ K @ T - rigid).max() / np.abs(rigid).max()))
    return errors


@pytest.mark.parametrize("model, pose", LIMIT, ids=[m for m, _ in LIMIT])
def test_as_the_structure_becomes_rigid_exact_tends_to_the_rigid_model_along_the_motions(model, pose, tmp_path):
    """T^T K T, T the twists the rigid chains permit (at the analysis point), against the rigid
    model's (the graph route without structure): the error falls as 1/s, s the structure's
    stiffness factor (measured: a factor 10 per decade within 0.2 % from s = 100; 3e-9 to 1.3e-5
    at s = 1e4)."""
    errors = rigid_limit_errors(model, pose, tmp_path, (100.0, 1000.0, 10000.0))
    assert errors[-1] < 2e-5, errors
    for coarse, fine in zip(errors, errors[1:]):
        assert 9.95 < coarse / fine < 10.05, errors
