"""The MJCF importer against MuJoCo itself: for every MJCF file the package ships or tests, the world
placements of every body, joint (anchor, axis) and site of the URDF tree it writes (built by Pinocchio)
equal MuJoCo's (``mj_kinematics``) at qpos0, at the keyframes and at 20 random configurations within
the joints' ranges, to 1e-12; the closures' frames are the points and frames MuJoCo's equality
constraints compare; the couplings are MuJoCo's joint equalities (its residual vanishes where the
coupling says); the joint and tendon springs and the servos are MuJoCo's passive and actuator forces.
The small models in tests/formats/mjcf/ are pm2e-pin's own (two of them after the structure of MuJoCo
Menagerie's Robotiq 2F-85 and Agility Cassie)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco  # in the test extras: a missing one fails, not skips
import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS
from lxml import etree

from pm2e_pin.formats.mjcf import read_mjcf
from pm2e_pin.formats.mjcf_compiler import Defaults, read_compiler
from pm2e_pin.formats.mjcf_schema import resolve_includes
from pm2e_pin.formats.mjcf_tree import read_tree
from pm2e_pin.model.extension_xml import read_extension, write_couplings_and_tendons
from pm2e_pin.model.urdf import pinocchio_urdf, read_xml
from pm2e_pin.model.extension import NS

HERE = Path(__file__).parent / "mjcf"
FILES = sorted(HERE.glob("*.xml")) + [MODELS / "three_rps.mjcf.xml"]
TOL = 1e-12


class Imported:
    """An MJCF file as the importer reads it, and MuJoCo's model of it."""

    def __init__(self, path: Path):
        doc = resolve_includes(read_xml(path).getroot(), str(path))
        self.tree = read_tree(doc, read_compiler(doc, str(path)), Defaults(doc), str(path))
        self.root, self.ext, self.notes = read_mjcf(str(path), False, None)
        self.model = pin.buildModelFromXML(pinocchio_urdf(etree.tostring(self.root, encoding="unicode")))
        self.data = self.model.createData()
        self.mj = mujoco.MjModel.from_xml_path(str(path))
        self.d = mujoco.MjData(self.mj)

    def floating(self, joint: str) -> bool:
        return self.model.existJointName(joint)

    def q(self, qpos, values: dict | None = None) -> np.ndarray:
        """Pinocchio's configuration of MuJoCo's ``qpos`` (the URDF joints' values: ``values``, default
        the tree's of ``qpos``; a floating body's pose from qpos)."""
        q = pin.neutral(self.model)
        for name, v in (values if values is not None else self.tree.joint_values(qpos)).items():
            q[self.model.idx_qs[self.model.getJointId(name)]] = v
        adr = 0
        for j in self.tree.joints.values():
            if j.kind == "free" and self.floating(j.name):
                wxyz = qpos[adr + 3:adr + 7] / np.linalg.norm(qpos[adr + 3:adr + 7])
                X = pin.XYZQUATToSE3(np.r_[qpos[adr:adr + 3], wxyz[1:], wxyz[0]])
                i = self.model.idx_qs[self.model.getJointId(j.name)]
                q[i:i + 7] = pin.SE3ToXYZQUAT(self.tree.bodies[j.body].local.inverse() * X)
            adr += {"free": 7, "ball": 4}.get(j.kind, 1)
        return q

    def held_at_qpos0(self, qpos) -> np.ndarray:
        """``qpos`` with the free joints held fixed (the floating bases) at qpos0."""
        qpos, qpos0 = np.array(qpos, dtype=float), self.mj.qpos0
        for i in range(self.mj.njnt):
            if self.mj.jnt_type[i] == mujoco.mjtJoint.mjJNT_FREE and not self.floating(self.tree_name(i)):
                a = self.mj.jnt_qposadr[i]
                qpos[a:a + 7] = qpos0[a:a + 7]
        return qpos

    def tree_name(self, i: int) -> str:
        return list(self.tree.joints)[i]

    def random_qpos(self, rng) -> np.ndarray:
        qpos = self.mj.qpos0.copy()
        for i in range(self.mj.njnt):
            a, kind = self.mj.jnt_qposadr[i], self.mj.jnt_type[i]
            lo, hi = self.mj.jnt_range[i] if self.mj.jnt_limited[i] else (-np.pi, np.pi)
            if kind == mujoco.mjtJoint.mjJNT_HINGE:
                qpos[a] = rng.uniform(lo, hi)
            elif kind == mujoco.mjtJoint.mjJNT_SLIDE:
                qpos[a] = rng.uniform(*(self.mj.jnt_range[i] if self.mj.jnt_limited[i] else (-0.1, 0.1)))
            elif kind == mujoco.mjtJoint.mjJNT_BALL:
                qpos[a:a + 4] = rng.normal(size=4)
            elif self.floating(self.tree_name(i)):
                qpos[a:a + 3] += rng.uniform(-0.1, 0.1, 3)
                qpos[a + 3:a + 7] = rng.normal(size=4)
        return self.held_at_qpos0(qpos)

    def place(self, qpos, values: dict | None = None) -> None:
        """Both models at MuJoCo's ``qpos`` (Pinocchio's joints at ``values`` if given)."""
        self.d.qpos[:] = qpos
        mujoco.mj_kinematics(self.mj, self.d)
        q = self.q(qpos, values)
        pin.framesForwardKinematics(self.model, self.data, q)
        pin.computeJointJacobians(self.model, self.data, q)

    def frame(self, name: str) -> pin.SE3:
        return self.data.oMf[self.model.getFrameId(name, pin.BODY)]


def assert_same_placements(m: Imported) -> None:
    mj, d = m.mj, m.d
    for i in range(1, mj.nbody):
        M = m.frame(mj.body(i).name or f"__body{i}")
        assert np.abs(M.translation - d.xpos[i]).max() < TOL, mj.body(i).name
        assert np.abs(M.rotation - d.xmat[i].reshape(3, 3)).max() < TOL, mj.body(i).name
    for i in range(mj.njnt):
        kind, name = mj.jnt_type[i], mj.joint(i).name
        if kind == mujoco.mjtJoint.mjJNT_FREE:
            continue
        first = f"{name}_x" if kind == mujoco.mjtJoint.mjJNT_BALL else name
        jid = m.model.getJointId(first)
        anchor = m.data.oMi[jid].translation
        if kind != mujoco.mjtJoint.mjJNT_BALL:
            J = pin.getJointJacobian(m.model, m.data, jid, pin.WORLD)[:, m.model.joints[jid].idx_v]
            axis = J[3:] if kind == mujoco.mjtJoint.mjJNT_HINGE else J[:3]
            assert np.abs(axis - d.xaxis[i]).max() < TOL, name
        if kind == mujoco.mjtJoint.mjJNT_SLIDE:  # MuJoCo's anchor is where the slide starts from: q = ref
            adr = mj.jnt_qposadr[i]
            anchor = anchor - (d.qpos[adr] - mj.qpos0[adr]) * axis
        assert np.abs(anchor - d.xanchor[i]).max() < TOL, name
    for i in range(mj.nsite):
        if mj.site(i).name:
            M = m.frame(mj.site(i).name)
            assert np.abs(M.translation - d.site_xpos[i]).max() < TOL, mj.site(i).name
            assert np.abs(M.rotation - d.site_xmat[i].reshape(3, 3)).max() < TOL, mj.site(i).name


@pytest.fixture(scope="module", params=FILES, ids=lambda p: p.name)
def imported(request):
    return Imported(request.param)


def test_placements_equal_mujocos_at_qpos0_and_random_configurations(imported):
    rng = np.random.default_rng(20)
    for qpos in [imported.mj.qpos0] + [imported.random_qpos(rng) for _ in range(20)]:
        imported.place(qpos)
        assert_same_placements(imported)


def test_keyframes_are_named_poses_of_mujocos_joint_values(imported):
    """Each <key> is a named pose whose joint values place the tree where MuJoCo's key_qpos places it
    (a ball's quaternion as its three angles; the floating bases at qpos0): the motors' values held, the
    other joints' the assembly's starting guess (a keyframe's loops may be open)."""
    mj = imported.mj
    assert list(imported.ext.poses) == [mj.key(k).name or f"key{k}" for k in range(mj.nkey)]
    for k, pose in enumerate(imported.ext.poses.values()):
        roles = imported.ext.joints
        if any(r.role == "actuated" for n, r in roles.items() if n in {**pose.joints, **pose.seeds}):
            assert all(roles[n].role == "actuated" for n in pose.joints)
            assert not any(roles[n].role == "actuated" for n in pose.seeds)
        else:  # no motor: every value held
            assert not pose.seeds
        imported.place(imported.held_at_qpos0(mj.key_qpos[k]), {**pose.seeds, **pose.joints})
        assert_same_placements(imported)


def test_the_closures_frames_are_where_mujocos_equalities_compare(imported):
    """At random configurations: a connect's two frames are MuJoCo's two anchor points, a weld's two
    frames MuJoCo's points and body2's orientation against body1's times relpose (body or site
    semantics); at qpos0 they coincide (MuJoCo builds the body-semantic ones so, but for a weld's
    explicit relpose) unless a note says they do not."""
    mj, d = imported.mj, imported.d
    loops = {lp.name: lp for lp in imported.ext.loops}
    count, rng = {}, np.random.default_rng(3)
    for i in range(mj.neq):
        kind = {int(mujoco.mjtEq.mjEQ_CONNECT): "connect", int(mujoco.mjtEq.mjEQ_WELD): "weld"}.get(int(mj.eq_type[i]),
                                                                                                 "joint")
        count[kind] = count.get(kind, 0) + 1
        name = mj.eq(i).name or f"{kind}{count[kind]}"
        if kind == "joint" or not mj.eq_active0[i]:
            assert name not in loops
            continue
        loop, data, sites = loops[name], mj.eq_data[i], mj.eq_objtype[i] == mujoco.mjtObj.mjOBJ_SITE
        for n, qpos in enumerate([mj.qpos0] + [imported.random_qpos(rng) for _ in range(5)]):
            imported.place(qpos)
            a, b = imported.frame(loop.link), imported.frame(loop.to)
            if sites:
                ids = mj.eq_obj1id[i], mj.eq_obj2id[i]
                want = [(d.site_xpos[s], d.site_xmat[s].reshape(3, 3)) for s in ids]
            else:
                R = [d.xmat[b_].reshape(3, 3) for b_ in (mj.eq_obj1id[i], mj.eq_obj2id[i])]
                x = [d.xpos[b_] for b_ in (mj.eq_obj1id[i], mj.eq_obj2id[i])]
                if kind == "connect":
                    want = [(x[0] + R[0] @ data[0:3], None), (x[1] + R[1] @ data[3:6], None)]
                else:
                    w, qx, qy, qz = data[6:10] / np.linalg.norm(data[6:10])
                    Rrel = pin.Quaternion(w, qx, qy, qz).toRotationMatrix()
                    want = [(x[0] + R[0] @ data[3:6], R[0] @ Rrel), (x[1] + R[1] @ data[0:3], R[1])]
            for M, (p, Rm) in zip((a, b), want):
                assert np.abs(M.translation - p).max() < TOL, name
                if kind == "weld":
                    assert np.abs(M.rotation - Rm).max() < TOL, name
            said_open = any(f"equality '{name}'" in note and "as the file places them (qpos0)" in note
                            for note in imported.notes)
            if n == 0:
                apart = max(np.abs(a.translation - b.translation).max(),
                            np.abs(a.rotation - b.rotation).max() if kind == "weld" else 0)
                assert (apart > 1e-9) == said_open, name


def _equality_residual(m: Imported, i: int) -> float:
    mujoco.mj_forward(m.mj, m.d)
    rows = (m.d.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY) & (m.d.efc_id == i)
    return float(np.abs(m.d.efc_pos[rows]).max())


@pytest.mark.parametrize("name", ["equalities.xml", "gripper_2f85.xml"])
def test_couplings_are_mujocos_joint_equalities(name):
    """q_joint = sum_k polycoef[k] (q_to - to_ref)^k + joint_ref, the refs MuJoCo's qpos0: MuJoCo's
    residual of the equality is zero where the coupling puts the joint, not 1e-3 rad beside it."""
    m = Imported(HERE / name)
    couplings = {c.name: c for c in m.ext.couplings}
    rng = np.random.default_rng(5)
    names = [m.mj.eq(i).name for i in range(m.mj.neq)]
    joint_eqs = [i for i in range(m.mj.neq) if m.mj.eq_type[i] == mujoco.mjtEq.mjEQ_JOINT]
    assert len(couplings) == len(joint_eqs) > 0
    for i in joint_eqs:
        c = couplings[names[i] or f"joint{joint_eqs.index(i) + 1}"]
        adr = m.mj.jnt_qposadr[m.mj.joint(c.joint).id]
        for _ in range(5):
            qpos = m.random_qpos(rng)
            if c.to is not None:
                qpos[m.mj.jnt_qposadr[m.mj.joint(c.to).id]] = rng.uniform(-0.5, 0.5)
            q_to = qpos[m.mj.jnt_qposadr[m.mj.joint(c.to).id]] if c.to is not None else 0.0
            m.d.qpos[:] = qpos
            m.d.qpos[adr] = c.value(q_to)
            assert _equality_residual(m, i) < TOL
            m.d.qpos[adr] = c.value(q_to) + 1e-3
            assert abs(_equality_residual(m, i) - 1e-3) < 1e-9


def _dofs(m: Imported) -> dict:
    return {m.mj.joint(i).name: m.mj.jnt_dofadr[i] for i in range(m.mj.njnt)
            if int(m.mj.jnt_type[i]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))}


@pytest.mark.parametrize("name", ["equalities.xml", "gripper_2f85.xml", "cassie_leg.xml"])
def test_springs_and_servos_are_mujocos_passive_and_actuator_forces(name):
    """The roles' springs (stiffness, rest) and the tendon springs with a rest give MuJoCo's spring
    forces at random configurations; the servos (rest: the current position) MuJoCo's actuator
    stiffness -d qfrc_actuator / dq (central differences, ctrl = 0)."""
    m = Imported(HERE / name)
    dofs, rng = _dofs(m), np.random.default_rng(8)
    roles = m.ext.joints
    for _ in range(5):
        qpos = m.random_qpos(rng)
        values = m.tree.joint_values(qpos)
        force = np.zeros(m.mj.nv)
        for joint, dof in dofs.items():
            r = roles[joint]
            if r.role != "zero_stiffness" and r.rest is not None:
                force[dof] -= r.stiffness * (values[joint] - r.rest)
        for t in m.ext.tendons:
            if t.rest is not None:
                for joint, coef in t.terms:
                    force[dofs[joint]] -= t.stiffness * (t.length(values) - t.rest) * coef
        m.d.qpos[:] = qpos
        m.d.qvel[:] = 0
        mujoco.mj_forward(m.mj, m.d)
        assert np.abs(m.d.qfrc_spring - force).max() < 1e-9 * max(1.0, np.abs(force).max())
        K = np.zeros((m.mj.nv, m.mj.nv))
        for joint, dof in dofs.items():
            if roles[joint].role == "actuated" and roles[joint].rest is None and roles[joint].stiffness:
                K[dof, dof] += roles[joint].stiffness
        for t in m.ext.tendons:
            if t.rest is None:
                c = np.zeros(m.mj.nv)
                for joint, coef in t.terms:
                    c[dofs[joint]] = coef
                K += t.stiffness * np.outer(c, c)
        K_mj = np.zeros_like(K)
        for joint, dof in dofs.items():
            adr = m.mj.jnt_qposadr[m.mj.joint(joint).id]
            f = []
            for h in (1e-6, -1e-6):
                m.d.qpos[:] = qpos
                m.d.qpos[adr] += h
                mujoco.mj_forward(m.mj, m.d)
                f.append(m.d.qfrc_actuator.copy())
            K_mj[:, dof] = -(f[0] - f[1]) / 2e-6
        assert np.abs(K - K_mj).max() < 1e-6 * max(1.0, np.abs(K_mj).max())


def test_the_tendons_lengths_are_mujocos():
    m = Imported(HERE / "equalities.xml")
    rng = np.random.default_rng(2)
    tendons = {t.name: t for t in m.ext.tendons}
    assert sorted(tendons) == ["pair", "servo_j1", "servo_tendon", "sum"]
    for _ in range(5):
        qpos = m.random_qpos(rng)
        m.d.qpos[:] = qpos
        mujoco.mj_forward(m.mj, m.d)
        values = m.tree.joint_values(qpos)
        for name, mj_name in (("sum", "sum"), ("pair", "pair"), ("servo_tendon", "servoed")):
            assert abs(tendons[name].length(values) - m.d.ten_length[m.mj.tendon(mj_name).id]) < TOL
    assert tendons["sum"].rest == 0.2 and tendons["pair"].rest == pytest.approx(m.mj.tendon_lengthspring[1][0])
    assert tendons["servo_tendon"].stiffness == pytest.approx(11 * 1.5 ** 2)
    assert tendons["servo_j1"].terms == (("j1", 1.0),) and tendons["servo_j1"].stiffness == pytest.approx(160)


def test_what_the_equalities_file_says_about_itself():
    m = Imported(HERE / "equalities.xml")
    notes = " ".join(m.notes)
    assert "equality 'c_off'" in notes and "left out" in notes and "c_off" not in {lp.name for lp in m.ext.loops}
    assert "equality 'w_relpose'" in notes and "torquescale ignored" in notes
    assert "equality 'c_sites'" in notes and "as the file places them (qpos0)" in notes
    kinds = {lp.name: (lp.kind, lp.link, lp.to) for lp in m.ext.loops}
    assert kinds["w_sites"] == ("weld", "s1", "t2") and kinds["c_world"][0] == "ball"
    couple, hold = m.ext.couplings
    assert (couple.joint, couple.to, couple.polycoef, couple.joint_ref, couple.to_ref) == \
        ("j2", "k1", (0.1, 2.0, -0.5, 0.3), -0.2, 0.05)
    assert (hold.joint, hold.to, hold.polycoef, hold.value(0.0)) == ("n1", None, (0.25,), pytest.approx(0.45))
    roles = m.ext.joints
    assert (roles["j1"].role, roles["j1"].stiffness, roles["j1"].rest, roles["j1"].seed) == \
        ("actuated", 2.0, 0.5, 0.3)
    assert (roles["k2"].role, roles["k2"].stiffness, roles["k2"].rest) == ("actuated", 7.0, None)
    assert (roles["k1"].role, roles["j2"].role, roles["n1"].role) == ("passive_compliant", "zero_stiffness",
                                                                      "actuated")


def test_the_gripper_as_the_2f85_is_written():
    """Both fingers' loops (connects between moving bodies), the drivers' coupling, the servo on the
    drivers' tendon (kp 100 from the general actuator's class bias), the spring links' springs."""
    m = Imported(HERE / "gripper_2f85.xml")
    assert [(lp.name, lp.kind) for lp in m.ext.loops] == [("connect1", "ball"), ("connect2", "ball")]
    (c,) = m.ext.couplings
    assert (c.joint, c.to, c.polycoef) == ("right_driver_joint", "left_driver_joint", (0.0, 1.0))
    (t,) = m.ext.tendons
    assert (t.name, t.terms, t.stiffness, t.rest) == \
        ("fingers", (("right_driver_joint", 0.5), ("left_driver_joint", 0.5)), 100.0, None)
    spring = m.ext.joints["right_spring_link_joint"]
    assert (spring.role, spring.stiffness, spring.rest) == ("passive_compliant", 0.06, 2.5)
    assert m.ext.joints["right_driver_joint"].role == "zero_stiffness"


def test_the_leg_as_cassie_is_written():
    """The pelvis's free joint is the floating base, held fixed with a note; knee and tarsus are seeded
    at their ref (the URDF joint is MuJoCo's qpos); the ball rod is three revolutes; the springs and
    motors have their roles; the keyframe is a pose."""
    m = Imported(HERE / "cassie_leg.xml")
    assert not m.floating("pelvis__free")
    assert any("free joint 'pelvis__free' of body 'pelvis': the floating base, held where the file puts it" in n
               for n in m.notes)
    roles = m.ext.joints
    assert roles["knee"].seed == pytest.approx(np.radians(-45)) and roles["tarsus"].seed == pytest.approx(
        np.radians(58))
    assert (roles["heel_spring"].stiffness, roles["heel_spring"].rest) == (1250.0, pytest.approx(np.radians(4)))
    assert roles["knee"].role == "actuated" and roles["knee"].stiffness is None
    assert [roles[n].role for n in ("achilles_rod_x", "achilles_rod_y", "achilles_rod")] == ["zero_stiffness"] * 3
    assert [lp.kind for lp in m.ext.loops] == ["ball", "ball"] and list(m.ext.poses) == ["home"]
    assert m.ext.poses["home"].joints["knee"] == -1.2


def test_a_free_body_the_closures_hold_stays_floating():
    assert Imported(HERE / "conventions.xml").floating("free")
    assert Imported(MODELS / "three_rps.mjcf.xml").floating("platform_free")


def test_couplings_and_tendon_springs_round_trip_through_the_pm2e_elements():
    m = Imported(HERE / "equalities.xml")
    root = etree.Element("robot", nsmap={"pm2e": NS})
    write_couplings_and_tendons(root, m.ext)
    again = read_extension(etree.fromstring(etree.tostring(root)), "x.urdf")

    def plain(items):
        return [replace(i, where="") for i in items]
    assert plain(again.couplings) == plain(m.ext.couplings) and plain(again.tendons) == plain(m.ext.tendons)


def test_the_gripper_is_described_as_the_file_gives_it(capsys):
    """``pm2e info`` of the 2F-85 copy as the issue's command gives it (pads as end-effectors, couplers
    locked): a tree with closures, the coupling and the tendon servo as MuJoCo defines them, one mobility
    (1: both fingers through the coupled drivers), the redundant rows of the two planar loops' balls."""
    from pm2e_pin.cli import main
    assert main(["info", str(HERE / "gripper_2f85.xml"), "--ee-link", "right_pad,left_pad", "--lock",
                 "right_coupler_joint,left_coupler_joint"]) == 0
    out = capsys.readouterr().out
    assert "coupling joint1: right_driver_joint = 0 + 1 d^1, d = left_driver_joint - 0" in out
    assert "tendon spring fingers: k = 100 on 0.5 right_driver_joint + 0.5 left_driver_joint" in out
    assert [line for line in out.splitlines() if line.startswith("mobility")] == [
        "mobility: 1 (at pose 'home', closure equations: 19, 2 of them redundant (left out, rank-revealing))"]
    assert "right_coupler_joint        revolute  locked" in out


def test_missing_meshes_and_textures_are_no_error(tmp_path):
    """The analysis never opens an asset: a model whose mesh files are not there imports, with a note."""
    text = (HERE / "gripper_2f85.xml").read_text().replace(
        "  <worldbody>", '  <asset><mesh name="palm" file="assets/palm.stl"/><texture name="t" type="2d" '
        'file="assets/t.png"/></asset>\n  <worldbody>', 1).replace(
        '<geom size="0.02"/>', '<geom type="mesh" mesh="palm"/>', 1)
    (tmp_path / "g.xml").write_text(text)
    root, ext, notes = read_mjcf(str(tmp_path / "g.xml"), False, None)
    assert len(ext.loops) == 2 and any("<asset> (meshes, textures and materials)" in n for n in notes)


def test_an_included_worldbody_adds_its_bodies_where_mujoco_does(tmp_path):
    (tmp_path / "arm.xml").write_text('<mujoco><worldbody><body name="second" pos="0 0.3 0" euler="0 30 0">'
                                      '<joint name="s1" axis="1 0 0" ref="20"/><geom size="0.01"/>'
                                      '<site name="tip" pos="0.1 0 0"/></body></worldbody></mujoco>')
    (tmp_path / "m.xml").write_text('<mujoco><worldbody><body name="first" pos="0.1 0 0"><joint name="f1"/>'
                                    '<geom size="0.01"/></body></worldbody><include file="arm.xml"/></mujoco>')
    m = Imported(tmp_path / "m.xml")
    assert list(m.tree.bodies) == ["world", "first", "second"]
    rng = np.random.default_rng(4)
    for qpos in [m.mj.qpos0] + [m.random_qpos(rng) for _ in range(5)]:
        m.place(qpos)
        assert_same_placements(m)
