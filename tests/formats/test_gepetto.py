"""Gepetto's example-parallel-robots conventions (pm2e_pin/formats/gepetto.py), on small models written
with them (tests/formats/gepetto/): closure frames that are *joints* (``closedloop1_A`` is a
``<joint>``), loops open at the neutral configuration (assembly closes them, the motors held), revolutes
without lower/upper limits, Gepetto's joint replacements (``CARDAN``, ``SPHERICAL``), a ``6d`` weld on a
planar loop (three redundant closure rows, and the idle spin of the two coaxial closure revolutes).

The numbers are checked against what does not go through the elastic engine: Pinocchio's own placements
of the frames the YAML names, a plain planar pm2e model of the same five-bar, and the motors' compliance
J K^-1 J^T with J from central differences of the rigid assembly."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from support import pm2e

import pm2e_pin
from pm2e_pin.formats import load_mechanism
from pm2e_pin.kinematics.assembly import assemble, home_configuration
from pm2e_pin.model.urdf import CONTINUOUS_LIMIT
from pm2e_pin.model.extension import JointRole
from pm2e_pin.model.poses import Pose
from pm2e_pin.statics.compliance import compliance
from pm2e_pin.statics.mobility import mobility
from pm2e_pin.statics.options import AnalysisOptions

HERE = Path(__file__).parent / "gepetto"
FIVE = HERE / "five_bar" / "robot.urdf"  # 6d weld between two joint frames, planar loop
BALL = HERE / "ball_five_bar" / "robot.urdf"  # 3d closure between two links 4.3 mm apart, a cardan
PLAIN = HERE / "five_bar_plain.urdf"  # FIVE as a plain planar pm2e model
MOTOR_K = {"mot1": 100.0, "mot2": 250.0}
PLAIN_K = 100.0  # the plain model's motors (FIVE's are given on the command line)
#: the motors' values (rad) of the poses the properties are checked at; {} is the home pose (motors at 0)
POSES = [{}, {"mot1": 0.2, "mot2": -0.1}, {"mot1": -0.3, "mot2": 0.25}, {"mot1": 0.15, "mot2": 0.35}]
H = 1e-6  # rad: the central differences' step


def motors(k: dict) -> dict:
    return {n: JointRole(n, "actuated", v) for n, v in k.items()}


def at(mech, joints: dict):
    """The configuration with the motors at ``joints`` (forward kinematics from the home pose)."""
    home = home_configuration(mech)
    return assemble(mech, Pose({}, None, joints), start=home) if joints else home


def copy(tmp_path, model: Path) -> Path:
    shutil.copytree(model.parent, tmp_path / model.parent.name)
    return tmp_path / model.parent.name / model.name


def test_a_closure_between_joint_frames_closes_their_child_links():
    mech = load_mechanism(FIVE, joint_stiffness=motors(MOTOR_K))
    (cl,) = mech.closures
    names = {mech.model.frames[f].name for f in (cl.frame_a, cl.frame_b)}
    assert names == {"sphere1", "sphere2"}  # the children of the revolutes closedloop1_A and closedloop1_B
    assert "closedloop1_A" in cl.loop.where and cl.kind == "weld"
    assert mech.joint("mot1").role.role == "actuated" and mech.joint("free1").role.role == "zero_stiffness"
    assert mech.limits(mech.joint("free1").joint_id) == (-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT)
    assert any("without lower/upper limits taken as unlimited" in n for n in mech.source.imported)


def _named_frames(mech, model_file: Path):
    from pm2e_pin.formats.gepetto import read_closures
    spec = read_closures(str(model_file.parent / "robot.yaml"))
    return spec["closed_loop"][0], spec["type"][0]


def _gap(model, data, a: str, b: str, kind: str) -> float:
    Ma, Mb = data.oMf[model.getFrameId(a)], data.oMf[model.getFrameId(b)]
    if kind == "3d":
        return float(np.linalg.norm(Ma.translation - Mb.translation))
    return float(np.linalg.norm(pin.log6(Ma.actInv(Mb)).vector))


@pytest.mark.parametrize("model", [FIVE, BALL], ids=["6d joint frames", "3d links"])
@pytest.mark.parametrize("joints", POSES, ids=[str(p) for p in POSES])
def test_the_named_frames_meet_on_pinocchios_placements_after_assembly(model, joints):
    """The loop is open as drawn; after assembly the frames the YAML names (by their names, of any
    frame type) coincide in Pinocchio's placements, and the motors are where they were put."""
    mech = load_mechanism(model, joint_stiffness=motors(MOTOR_K))
    (a, b), kind = _named_frames(mech, model)
    data = pin.Data(mech.model)
    pin.framesForwardKinematics(mech.model, data, pin.neutral(mech.model))
    assert _gap(mech.model, data, a, b, kind) > 4e-3  # open at the neutral configuration
    cfg = at(mech, joints)
    pin.framesForwardKinematics(mech.model, data, cfg.q)
    assert _gap(mech.model, data, a, b, kind) < 1e-10
    for name, value in joints.items():  # the motors given are held where they were put
        assert abs(cfg.joint_value(mech, name) - value) < 1e-12
    if model == FIVE:  # no joint replaced: the file's own tree, read by Pinocchio alone, at the same joint values
        own = pin.buildModelFromUrdf(str(model))
        q = pin.neutral(own)
        for j in range(1, own.njoints):
            q[own.idx_qs[j]] = cfg.joint_value(mech, own.names[j])
        own_data = own.createData()
        pin.framesForwardKinematics(own, own_data, q)
        assert _gap(own, own_data, a, b, kind) < 1e-10


@pytest.mark.parametrize("joints", POSES, ids=[str(p) for p in POSES])
def test_the_gepetto_five_bar_has_the_compliance_of_the_same_plain_planar_model(joints):
    """The 6d weld of two joint frames on a planar loop (spatial analysis: three closure rows
    redundant, an idle spin held) gives the compliance of the plain planar model with a point
    closure at the pin, in its plane, and none out of it."""
    gep = load_mechanism(FIVE, joint_stiffness=motors({"mot1": PLAIN_K, "mot2": PLAIN_K}))
    plain = pm2e_pin.load_mechanism(PLAIN)
    cg = at(gep, joints)
    cp = at(plain, {n: cg.joint_value(gep, n) for n in ("mot1", "mot2")})  # home: where the import's home put them
    ee = "effector"
    assert np.allclose(cg.reference_point(ee), cp.reference_point(ee), atol=1e-12)
    Cg = compliance(gep, cg, AnalysisOptions(loading="none")).C
    Cp = compliance(plain, cp, AnalysisOptions(loading="none")).C
    rows = [Cg.rows.index(a) for a in Cp.rows]  # rz x y
    scale = np.abs(Cp.values).max()
    assert np.abs(Cg.values[np.ix_(rows, rows)] - Cp.values).max() < 1e-9 * scale
    out = [i for i in range(6) if i not in rows]
    assert np.abs(Cg.values[out]).max() < 1e-12 * scale


def _fd_compliance(mech, cfg, k: dict) -> np.ndarray:
    """J K^-1 J^T, J: the end-effector's twist (world axes, at its reference point) per motor
    rotation, by central differences of the rigid assembly (no elastic model)."""
    cols = []
    for name in k:
        ends = []
        for s in (1, -1):
            joints = {n: cfg.joint_value(mech, n) + (s * H if n == name else 0.0) for n in k}
            ends.append(assemble(mech, Pose({}, None, joints), start=cfg))
        (ee,) = mech.end_effectors
        w = pin.log3(ends[0].ee[ee].rotation @ ends[1].ee[ee].rotation.T) / (2 * H)
        v = (ends[0].reference_point(ee) - ends[1].reference_point(ee)) / (2 * H)
        cols.append(np.concatenate((w, v)))
    J = np.array(cols).T
    return J @ np.diag([1 / v for v in k.values()]) @ J.T


@pytest.mark.parametrize("model", [FIVE, BALL], ids=["6d joint frames", "3d links"])
@pytest.mark.parametrize("joints", POSES, ids=[str(p) for p in POSES])
def test_the_compliance_is_the_motors_compliance_through_the_assembly(model, joints):
    mech = load_mechanism(model, joint_stiffness=motors(MOTOR_K))
    cfg = at(mech, joints)
    result = compliance(mech, cfg, AnalysisOptions(loading="none"))
    C = result.C.values
    assert result.rank == 2 and np.isfinite(C).all()
    assert np.abs(C - _fd_compliance(mech, cfg, MOTOR_K)).max() < 1e-8 * np.abs(C).max()


def test_info_says_how_many_closure_rows_are_redundant(capfd):
    code, out, err = pm2e(capfd, "info", FIVE, "--joint-stiffness", "mot1=100,mot2=100")
    assert code == 0, err
    (line,) = [x for x in out if x.startswith("mobility:")]
    assert line == ("mobility: 2 (at pose 'home', closure equations: 6, 3 of them redundant (left out, "
                    "rank-revealing))")
    mech = load_mechanism(FIVE, joint_stiffness=motors(MOTOR_K))
    mob = mobility(mech, home_configuration(mech))
    assert (mob.dof, mob.redundant) == (2, 3)
    ball = load_mechanism(BALL, joint_stiffness=motors(MOTOR_K))
    assert mobility(ball, home_configuration(ball)).dof == 2


def test_stiffness_of_a_gepetto_model_on_the_command_line_gives_its_compliance(capfd):
    code, out, err = pm2e(capfd, "stiffness", FIVE, "--joint-stiffness", "mot1=100,mot2=250", "--loading", "none",
                          "--compliance", "--json")
    assert code == 0, err
    data = json.loads("\n".join(out))
    C = np.array(data["C"])
    mech = load_mechanism(FIVE, joint_stiffness=motors(MOTOR_K))
    reference = compliance(mech, home_configuration(mech), AnalysisOptions(loading="none")).C.values
    assert C.shape == (6, 6) and np.abs(C - reference).max() < 1e-12 * np.abs(C).max()


def test_a_pair_that_cannot_close_names_both_frames_and_their_distance(tmp_path, capfd):
    """A frame 1 m off the five-bar's plane cannot meet a frame of its legs: the error names both and says
    how far apart they stay (the in-plane part closes, the 1 m does not)."""
    urdf = copy(tmp_path, FIVE)
    text = urdf.read_text().replace("</robot>", '<link name="far"/>\n<joint name="far_frame" type="fixed">\n'
                                    '  <origin xyz="0 0.5 1" rpy="0 0 0"/>\n  <parent link="base"/>\n'
                                    '  <child link="far"/>\n</joint>\n</robot>')
    urdf.write_text(text)
    (urdf.parent / "robot.yaml").write_text("closed_loop: [['closedloop1_A', 'far']]\ntype: ['6d']\n"
                                            "name_mot: ['mot1', 'mot2']\n")
    code, out, err = pm2e(capfd, "stiffness", urdf, "--joint-stiffness", "mot1=100,mot2=100", "--loading", "none")
    assert code == 2 and len(err) == 1
    assert "pose 'home': unreachable: loop 'closedloop1_A__far' cannot close: its frames 'sphere1' and 'far'" \
           in err[0] and "closed_loop[0] ['closedloop1_A', 'far']" in err[0]
    assert " stay 1 m apart " in err[0]


def test_a_spherical_joint_becomes_three_revolutes_about_its_frame_at_its_origin(tmp_path):
    urdf = copy(tmp_path, BALL)
    yaml = urdf.parent / "robot.yaml"
    yaml.write_text(yaml.read_text().replace("CARDAN", "SPHERICAL"))
    mech = load_mechanism(urdf, joint_stiffness=motors(MOTOR_K))
    own = pin.buildModelFromUrdf(str(urdf))  # the file as drawn, the joint a revolute
    names = ["cardan_elbow_X", "cardan_elbow_Y", "cardan_elbow_Z"]
    assert all(mech.joint(n).role.role == "zero_stiffness" for n in names)
    rng = np.random.default_rng(3)
    for _ in range(5):
        angles = rng.uniform(-1.2, 1.2, 3)
        q = pin.neutral(mech.model)
        for n, a in zip(names, angles):
            q[mech.joint(n).idx_q] = a
        data = pin.Data(mech.model)
        pin.framesForwardKinematics(mech.model, data, q)
        own_data = own.createData()
        pin.framesForwardKinematics(own, own_data, pin.neutral(own))
        parent = own_data.oMf[own.getFrameId("rod2", pin.BODY)]
        origin = own.jointPlacements[own.getJointId("cardan_elbow")]
        R = pin.utils.rotate("x", angles[0]) @ pin.utils.rotate("y", angles[1]) @ pin.utils.rotate("z", angles[2])
        want = parent * origin * pin.SE3(R, np.zeros(3))
        got = data.oMf[mech.model.getFrameId("rod2_b", pin.BODY)]
        assert np.abs(got.homogeneous - want.homogeneous).max() < 1e-12


def test_revolute_and_prismatic_joints_without_limits_are_unlimited_others_keep_theirs(tmp_path):
    from pm2e_pin.formats.gepetto import read_gepetto
    urdf = copy(tmp_path, FIVE)
    text = urdf.read_text().replace('<joint name="free2" type="revolute">', '<joint name="free2" type="prismatic">')
    text = text.replace('<joint name="mot2" type="revolute">\n  <origin xyz="0.15 0 0" rpy="0 0 0"/>\n'
                        '  <parent link="base"/>\n  <child link="rod2"/>\n  <axis xyz="0 0 1"/>\n'
                        '  <limit effort="1" velocity="20"/>',
                        '<joint name="mot2" type="revolute">\n  <origin xyz="0.15 0 0" rpy="0 0 0"/>\n'
                        '  <parent link="base"/>\n  <child link="rod2"/>\n  <axis xyz="0 0 1"/>\n'
                        '  <limit lower="-1" upper="2" effort="1" velocity="20"/>')
    urdf.write_text(text)
    root, ext, notes = read_gepetto(str(urdf), str(urdf.parent / "robot.yaml"), False)
    limits = {el.get("name"): (float(el.find("limit").get("lower")), float(el.find("limit").get("upper")))
              for el in root.findall("joint") if el.find("limit") is not None}
    assert limits["free2"] == limits["mot1"] == (-CONTINUOUS_LIMIT, CONTINUOUS_LIMIT)  # prismatic and revolute
    assert limits["mot2"] == (-1.0, 2.0)
    (note,) = [n for n in notes if "without lower/upper limits" in n]
    assert "free2" in note and "mot2" not in note


def test_the_catalogue_script_tables_each_robot_with_its_result(tmp_path):
    """scripts/gepetto_catalogue.py on a folder of robots (here the test models, and one whose loop cannot
    close): one row per robot, C where K is infinite, the refusal's one line where pm2e refuses."""
    import subprocess
    import sys
    from conftest import ROOT
    robots = tmp_path / "robots"
    for model in (FIVE, BALL):
        shutil.copytree(model.parent, robots / model.parent.name)
    shutil.copytree(FIVE.parent, robots / "unclosable")  # a frame 1 m off the plane
    urdf = robots / "unclosable" / "robot.urdf"
    urdf.write_text(urdf.read_text().replace("</robot>", '<link name="far"/>\n<joint name="far_frame" type="fixed">\n'
                                             '  <origin xyz="0 0.5 1" rpy="0 0 0"/>\n  <parent link="base"/>\n'
                                             '  <child link="far"/>\n</joint>\n</robot>'))
    (robots / "unclosable" / "robot.yaml").write_text("closed_loop: [['closedloop1_A', 'far']]\ntype: ['6d']\n"
                                                      "name_mot: ['mot1', 'mot2']\n")
    (robots / "five_bar" / "SOURCE.txt").write_text("tests/formats/gepetto/five_bar\n")
    page = tmp_path / "catalogue.md"
    out = subprocess.run([sys.executable, str(ROOT / "scripts" / "gepetto_catalogue.py"), str(robots), "-o", str(page)],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    rows = {line.split(" | ")[0].strip("| "): line for line in page.read_text().splitlines()
            if line.startswith("| ") and not line.startswith("| robot")}
    assert set(rows) == {"ball_five_bar", "five_bar", "unclosable"}
    assert "C of rank 2" in rows["five_bar"] and "3 of them redundant" in rows["five_bar"]
    assert "C of rank 2" in rows["ball_five_bar"]
    assert "refused: `pm2e: error:" in rows["unclosable"] and "cannot close" in rows["unclosable"]
    assert "independent least-squares solve" in rows["unclosable"]
    assert "- five_bar: tests/formats/gepetto/five_bar; `pm2e stiffness five_bar/robot.urdf" in page.read_text()


def test_a_closed_linkage_that_reaches_the_end_effector_only_through_the_base_is_left_out(tmp_path, capfd):
    """The five-bar's two legs hang on the base side by side and close on each other: no single joint's
    subtree holds the loop, yet it carries nothing to an arm beside it (Gepetto's two-legged kangaroo: the
    other leg's hip motor hangs on the base beside the hip). Analysed at the arm, the loop is left out and
    named, and the arm's compliance is its joint's, 1/k."""
    urdf = copy(tmp_path, FIVE)
    urdf.write_text(urdf.read_text().replace("</robot>", '<link name="arm"/>\n'
                                             '<joint name="arm_joint" type="revolute">\n'
                                             '  <origin xyz="0 -1 0" rpy="0 0 0"/>\n  <axis xyz="0 0 1"/>\n'
                                             '  <limit lower="-3" upper="3" effort="1" velocity="1"/>\n'
                                             '  <parent link="base"/>\n  <child link="arm"/>\n</joint>\n</robot>'))
    (urdf.parent / "robot.yaml").write_text((urdf.parent / "robot.yaml").read_text().replace(
        "name_mot: ['mot1', 'mot2']", "name_mot: ['mot1', 'mot2', 'arm_joint']"))
    k = {**MOTOR_K, "arm_joint": 40.0}
    mech = load_mechanism(urdf, joint_stiffness=motors(k), end_effector_link="arm")
    assert mech.ignored_closures == ("closedloop1_A__closedloop1_B",) and not mech.closures
    code, out, err = pm2e(capfd, "stiffness", urdf, "--ee-link", "arm", "--joint-stiffness",
                          ",".join(f"{n}={v:g}" for n, v in k.items()), "--loading", "none", "--compliance", "--json")
    assert code == 0, err
    data = json.loads("\n".join(out))
    C = np.array(data["C"])
    rz = data["axes"].index("rz")
    assert np.isclose(C[rz, rz], 1 / 40.0, rtol=1e-12, atol=0)


def test_every_loop_left_open_is_named_not_only_the_worst(tmp_path, capfd):
    """Two frames off the five-bar's plane, 1 m and 0.5 m: the error names the worse loop first and the
    other one, with its distance, where the assembly stopped (which loop is worst depends on where the
    solve stops when several cannot close)."""
    urdf = copy(tmp_path, FIVE)
    text = urdf.read_text().replace("</robot>", "".join(
        f'<link name="{n}"/>\n<joint name="{n}_frame" type="fixed">\n  <origin xyz="0 0.5 {z}" rpy="0 0 0"/>\n'
        f'  <parent link="base"/>\n  <child link="{n}"/>\n</joint>\n' for n, z in (("far", 1), ("near", 0.5)))
        + "</robot>")
    urdf.write_text(text)
    (urdf.parent / "robot.yaml").write_text("closed_loop: [['closedloop1_A', 'far'], ['closedloop1_B', 'near']]\n"
                                            "type: ['3d', '3d']\nname_mot: ['mot1', 'mot2']\n")
    code, out, err = pm2e(capfd, "stiffness", urdf, "--joint-stiffness", "mot1=100,mot2=100", "--loading", "none")
    assert code == 2 and len(err) == 1
    assert "loop 'closedloop1_A__far' cannot close" in err[0] and " stay 1 m apart " in err[0]
    assert "; also open where the assembly stopped: 'closedloop1_B__near' 0.5 m" in err[0]
