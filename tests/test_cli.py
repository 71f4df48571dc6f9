"""The ``pm2e`` command as a user runs it: output, JSON contract, and bad input."""
from __future__ import annotations

import json
import math

import pytest
from conftest import MODELS
from support import MINI, run


def test_info_lists_bodies_chains_roles_mobility_loops_and_poses():
    out = run("info", MODELS / "mechanism_I.urdf").stdout
    for text in ("bodies:", "platform (floating, end-effector 'ee')", "leg2: base -> platform, C = 3",
                 "leg2_p", "passive_compliant, k = 114.2 N/m, rest 0.092 m", "zero_stiffness",
                 "mobility: 3", "loops: leg1 (planar)", "I-e: ee: x=0.2,y=0.16,rz=-1.5708"):
        assert text in out, text


def test_stiffness_text_is_labelled_with_units():
    out = run("stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-a").stdout
    lines = out.splitlines()
    k = lines.index("K = -dW/dx, twists [rz x y]:")
    assert lines[k + 1].split() == ["rz", "x", "y"]  # the column labels, in order
    assert [row.split()[0] for row in lines[k + 2:k + 5]] == ["rz", "x", "y"]  # the row labels
    assert lines[k + 2].split()[1] == "0.1755" and lines[k + 3].split()[2] == "246"  # K[rz,rz], K[x,x]
    assert "N m/rad" in out and "N/m" in out
    assert "loading: thesis" in out


def test_stiffness_json_contract():
    data = json.loads(run("stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-a", "--json").stdout)
    for key in ("axes", "K", "wrench", "loading", "pose", "residual"):
        assert key in data
    assert data["axes"] == ["rz", "x", "y"]
    assert data["loading"] == "thesis"
    assert round(data["K"][1][1]) == 246
    assert data["pose"] == {"ee": {"x": 0.18, "y": 0.147, "rz": 0.0}}
    assert data["residual"] < 1e-9
    assert len(data["wrench"]) == 3


def test_explicit_pose_gives_the_named_result():
    named = json.loads(run("stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-d", "--json").stdout)
    explicit = json.loads(run("stiffness", MODELS / "mechanism_I.urdf", "--ee",
                              f"x=0.18,y=0.14,rz={math.pi / 4!r}", "--json").stdout)
    assert explicit["pose_name"] is None
    for a, b in zip(sum(named["K"], []), sum(explicit["K"], [])):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def test_spatial_explicit_pose_and_loading_options():
    data = json.loads(run("stiffness", MODELS / "griffis_duffy_6ups.urdf", "--pose", "GD", "--loading", "thesis",
                          "--moment-arm", "base", "--json").stdout)
    assert data["axes"] == ["rx", "ry", "rz", "x", "y", "z"] and data["moment_arm"] == "base"
    assert round(data["K"][1][0]) == -17  # Eq. 4.35
    exact = json.loads(run("stiffness", MODELS / "griffis_duffy_6ups.urdf", "--ee",
                           "x=0.1,y=0.04,z=0.12,roll=2.6,pitch=-0.6,yaw=0.8", "--loading", "exact",
                           "--finite-differences", "--json").stdout)
    K, K_fd = sum(exact["K"], []), sum(exact["K_fd"], [])
    assert max(abs(a - b) for a, b in zip(K, K_fd)) < 1e-6 * max(map(abs, K))


def test_serial_arm_on_the_command_line_only():
    from pm2e_pin.model.file_format import example_robot_data_dir
    urdf = f"{example_robot_data_dir()}/ur_description/urdf/ur10_robot.urdf"
    data = json.loads(run("stiffness", urdf, "--ee-link", "tool0", "--joint-stiffness", "*=1e5",
                          "--joints", "shoulder_lift_joint=-1.2,elbow_joint=1.5,wrist_2_joint=-1.5",
                          "--loading", "exact", "--json").stdout)
    assert len(data["K"]) == 6 and data["wrench"] == [0.0] * 6


def _write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


BAD_CLI = [
    ("not XML", lambda t: ["stiffness", _write(t, "bad.urdf", "<robot><link>"), "--pose", "x"],
     "bad.urdf: line 1: not well-formed XML"),
    ("loop naming a missing link", lambda t: ["info", _write(t, "m.urdf", MINI.replace('to="ee_a"', 'to="nope"'))],
     "m.urdf: line"),
    ("link with two parent joints", lambda t: ["info", _write(t, "m.urdf", MINI.replace(
        "<pm2e:mechanism",
        '<joint name="x" type="fixed"><parent link="ee"/><child link="tip"/></joint><pm2e:mechanism'))],
     'm.urdf: <link name="tip">: has two parent joints'),
    ("joint with no role", lambda t: ["info", _write(t, "m.urdf", MINI.replace(
        '<pm2e:joint name="j1" role="zero_stiffness"/>', ""))], 'm.urdf: <joint name="j1">: has no role'),
    ("negative stiffness", lambda t: ["info", _write(t, "m.urdf", MINI.replace('stiffness="100"', 'stiffness="-1"'))],
     'm.urdf: line 18: <pm2e:joint name="j2">: negative stiffness -1'),
    ("unreachable pose", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=0.9,y=0.1"],
     "mechanism_I.urdf: the given pose: unreachable"),
    ("singular leg configuration", lambda t: ["stiffness", MODELS / "ur10.pm2e.xml", "--pose", "wrist-singular"],
     "ur10.pm2e.xml: chain 'tool': its twists of permission are linearly dependent at pose 'wrist-singular'"),
    ("unknown pose", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--pose", "I-z"],
     "mechanism_I.urdf: pose 'I-z': unknown pose name"),
    ("bad coordinate", lambda t: ["stiffness", MODELS / "mechanism_I.urdf", "--ee", "x=0.18,z=1"],
     "--ee: unknown coordinate 'z'"),
]


@pytest.mark.parametrize("case, make, text", BAD_CLI, ids=[b[0] for b in BAD_CLI])
def test_bad_input_is_one_line_with_nonzero_exit(tmp_path, case, make, text):
    out = run(*make(tmp_path), check=False)
    assert out.returncode != 0
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "Traceback" not in out.stderr
    assert lines[0].startswith("pm2e: error: ") and text in lines[0], lines[0]


def test_info_shows_screws_and_overconstraint_of_lower_mobility_chains():
    out = run("info", MODELS / "mechanism_II.urdf").stdout
    for text in ("mobility: 1", "overconstrained: 9 wrenches of constraint, 4 redundant",
                 "twist of permission  leg2_r1", "twist of restriction virtual 1",
                 "wrench of actuation  leg3_r2", "wrench of constraint virtual 3", "(from the model file)",
                 "cross flexure on joint leg1_r2", "k = 1.629 N m/rad (Eq. 3.10)", "torsion polar"):
        assert text in out, text
    assert "(default rule: orthogonal complement)" in run("info", MODELS / "rrr_1dof.urdf").stdout


def test_structural_flags_select_eqs_3_29_and_3_30():
    base = ["stiffness", MODELS / "mechanism_II.urdf", "--pose", "II-a", "--json"]
    with_sc = json.loads(run(*base).stdout)
    without = json.loads(run(*base, "--no-structural").stdout)
    sv = json.loads(run(*base, "--torsion", "saint-venant").stdout)
    assert with_sc["structural"] is True and without["structural"] is False and sv["torsion"] == "saint-venant"
    assert round(with_sc["K"][4][4]) == 319 and round(without["K"][3][3]) == 197 and round(sv["K"][4][4]) == 218


# ----------------------------------------------------------------------------- PM2E


def test_pm2e_stiffness_json_contract():
    data = json.loads(run("stiffness", MODELS / "mechanism_III.urdf", "--pose", "III-a", "--frame", "measurement",
                          "--json").stdout)
    assert data["axes"] == ["e1.rz", "e1.x", "e1.y", "e2.rz", "e2.x", "e2.y"]
    assert data["frame"] == "measurement" and data["loading"] == "thesis"
    assert round(data["K"][1][1]) == 366 and round(data["K"][4][1]) == -85  # Eq. 6.34
    assert set(data["pose"]) == {"ee1", "ee2"} and set(data["reference_point"]) == {"ee1", "ee2"}
    assert len(data["wrench"]) == 6 and data["residual"] < 1e-9


def test_pm2e_explicit_poses_and_the_12x12_of_mechanism_IV():
    named = json.loads(run("stiffness", MODELS / "mechanism_IV.urdf", "--pose", "IV-b", "--json").stdout)
    explicit = json.loads(run("stiffness", MODELS / "mechanism_IV.urdf", "--ee1", "x=-0.07,z=0.2165",
                              "--ee2", "x=0.07,z=0.2165", "--json").stdout)
    assert len(named["K"]) == 12 and named["axes"][0] == "e1.rx" and named["axes"][-1] == "e2.z"
    for a, b in zip(sum(named["K"], []), sum(explicit["K"], [])):
        assert math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


def test_pm2e_wrench_command():
    out = run("wrench", MODELS / "mechanism_IV.urdf", "--pose", "b0", "--frame", "measurement").stdout
    assert "frame: measurement" in out and "e1.x=1.33092 N" in out
    data = json.loads(run("wrench", MODELS / "mechanism_IV.urdf", "--pose", "b0", "--relative-to", "a0",
                          "--frame", "measurement", "--json").stdout)
    assert data["relative_to"] == "a0" and len(data["wrench"]) == 12
    pm = json.loads(run("wrench", MODELS / "mechanism_I.urdf", "--pose", "I-c", "--json").stdout)
    assert pm["axes"] == ["rz", "x", "y"] and len(pm["wrench"]) == 3


BAD_PM2E = [
    ("--ee on a PM2E", ["stiffness", MODELS / "mechanism_III.urdf", "--ee", "x=0.1"], "give --ee1 and --ee2"),
    ("only --ee1", ["stiffness", MODELS / "mechanism_III.urdf", "--ee1", "x=0.1"], "give both end-effector poses"),
    ("unreachable pair", ["stiffness", MODELS / "mechanism_III.urdf", "--ee1", "x=0.02,y=0.18", "--ee2",
                          "x=0.34,y=0.18"], "mechanism_III.urdf: the given pose: unreachable"),
    ("--ee1 on a PM", ["stiffness", MODELS / "mechanism_I.urdf", "--ee1", "x=0.1"], "give --ee"),
    ("no measurement frames", ["stiffness", MODELS / "pm2e_five_legs.urdf", "--frame", "measurement"],
     "has no <pm2e:measurement> frame"),
]


@pytest.mark.parametrize("case, args, text", BAD_PM2E, ids=[b[0] for b in BAD_PM2E])
def test_pm2e_bad_input_is_one_line(case, args, text):
    out = run(*args, check=False)
    lines = out.stderr.strip().splitlines()
    assert out.returncode != 0 and len(lines) == 1 and text in lines[0], out.stderr


def test_info_of_a_pm2e_shows_its_graph_mobility_and_the_motions_it_permits():
    out = run("info", MODELS / "mechanism_IV.urdf").stdout
    for text in ("PM2E graph (Fig. 5.3):", "mobility: 2 (at pose 'a0', overconstrained"):
        assert text in out, text
    rows = out.split("permitted end-effector twists")[1].splitlines()[2:4]
    grip, lift = ([float(v) for v in r.split()] for r in rows)
    assert grip[3] == 1.0 and grip[9] == -1.0 and sum(map(abs, grip)) == 2.0  # e1.x = -e2.x: gripping
    assert lift[5] == 1.0 and lift[11] == 1.0 and sum(map(abs, lift)) == 2.0  # e1.z = e2.z: shared Z


def test_declared_directions_on_the_command_line_give_labelled_K_and_json(tmp_path):
    out = run("stiffness", MODELS / "five_bar.urdf", "--pose", "home")
    assert "twists [x y]" in out.stdout and "constrained (held, not in K): rz" in out.stdout
    data = json.loads(run("stiffness", MODELS / "delta.urdf", "--pose", "low", "--json").stdout)
    assert data["axes"] == ["x", "y", "z"] and len(data["K"]) == 3
    assert data["directions"] == {"platform": ["x", "y", "z"]}
    assert data["constrained_directions"] == ["rx", "ry", "rz"] and len(data["constraint_wrench"]) == 3
    plain = json.loads(run("stiffness", MODELS / "three_rps.urdf", "--json").stdout)
    assert "directions" not in plain  # nothing declared: the JSON of before
    data = json.loads(run("stiffness", MODELS / "three_rps.urdf", "--ee-directions", "rx ry z", "--json").stdout)
    assert data["axes"] == ["rx", "ry", "z"]
    bad = run("stiffness", MODELS / "three_rps.urdf", "--ee-directions", "translations", check=False)
    assert bad.returncode == 2 and "cannot move end-effector 'platform' along x y" in bad.stderr


def test_a_singular_K_gets_a_warning_naming_its_free_directions():
    out = run("stiffness", MODELS / "three_rps.urdf", "--no-structural")
    assert "pm2e: warning: K is singular (rank 5 of 6" in out.stderr and "no stiffness along" in out.stderr
    assert "warning" not in run("stiffness", MODELS / "three_rps.urdf").stderr


def test_info_of_an_mjcf_file_says_what_was_imported():
    out = run("info", MODELS / "three_rps.mjcf.xml")
    assert "imported: MJCF read as MuJoCo defines it" in out.stdout and "(ball: leg1__a = leg1__b)" in out.stdout


def test_export_writes_atomically_and_reports_bad_output(tmp_path):
    out = run("export", MODELS / "three_rps.mjcf.xml", "-o", tmp_path / "x.urdf")
    assert "wrote" in out.stdout and [p.name for p in tmp_path.iterdir()] == ["x.urdf"]
    bad = run("export", MODELS / "three_rps.mjcf.xml", "-o", tmp_path / "missing" / "x.urdf", check=False)
    assert bad.returncode == 2 and "-o: the directory" in bad.stderr and "does not exist" in bad.stderr
