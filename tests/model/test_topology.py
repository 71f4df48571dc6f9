"""model/topology.py: the bodies, joints with their roles, closures and legs found from the tree and
its loops match what each file declares (read here with lxml, independently of the package): Mechanisms
I-IV, the MJCF 3-RPS and the Gepetto 3-RPS; and what does not decompose into legs is named."""
from __future__ import annotations

import pytest
import yaml
from conftest import MODELS
from lxml import etree
from support import MINI

import pm2e_pin
from pm2e_pin.errors import ModelError
from pm2e_pin.model.extension import NS

MOVING = {"revolute", "prismatic", "continuous"}


def urdf_tree(root):
    """child link -> (joint name, type, parent link), and the root link."""
    parent = {j.find("child").get("link"): (j.get("name"), j.get("type"), j.find("parent").get("link"))
              for j in root.iter("joint")}
    links = [link.get("name") for link in root.iter("link")]
    (base,) = [link for link in links if link not in parent]
    return parent, base


def walk(parent, base, link):
    """Moving joints from the base-side body down to ``link`` (base to tip), and that body."""
    joints = []
    while link != base:
        name, kind, up = parent[link]
        if kind == "floating":
            break
        if kind in MOVING:
            joints.append(name)
        link = up
    return joints[::-1], link


def declared(path):
    """What a pm2e URDF declares: bodies, loops (name, type, chain joints, start, end), roles, the
    serial end-effector chains."""
    root = etree.parse(str(path)).getroot()
    parent, base = urdf_tree(root)
    bodies = [base] + [child for child, (_, kind, _) in parent.items() if kind == "floating"]
    loops = []
    for el in root.iter(f"{{{NS}}}loop"):
        j1, b1 = walk(parent, base, el.get("link"))
        j2, b2 = walk(parent, base, el.get("to"))
        assert not j2  # every bundled leg closes on a frame fixed to a body
        loops.append((el.get("name"), el.get("type"), j1, b1, b2))
    roles = {el.get("name"): el.get("role") for el in root.iter(f"{{{NS}}}joint")}
    moving = [j.get("name") for j in root.iter("joint") if j.get("type") in MOVING]
    return bodies, loops, roles, moving


@pytest.mark.parametrize("model", ["mechanism_I.urdf", "mechanism_II.urdf", "mechanism_III.urdf",
                                   "mechanism_IV.urdf", "griffis_duffy_6ups.urdf", "pm2e_five_legs.urdf"])
def test_legs_and_closures_are_the_files(model):
    bodies, loops, roles, moving = declared(MODELS / model)
    mech = pm2e_pin.load_mechanism(MODELS / model)
    assert mech.has_legs and mech.legs_problem is None
    assert sorted(mech.bodies) == sorted(bodies)
    assert [(c.name, c.kind) for c in mech.closures] == [(n, t) for n, t, *_ in loops]
    chains = {c.name: c for c in mech.chains}
    assert list(chains) == [n for n, *_ in loops]  # one chain per loop, no serial end-effector chain
    for name, _, joints, start, end in loops:
        c = chains[name]
        assert [j.name for j in c.joints] == joints and (c.start, c.end) == (start, end)
        assert [j.role.role for j in c.joints] == [roles[j] for j in joints]
        assert c.connectivity == len(joints) + c.pair_dofs
    assert sorted(j.name for j in mech.joints) == sorted(moving)
    # every moving joint belongs to exactly one chain (a leg is a branch of its own)
    owned = [j.name for c in mech.chains for j in c.joints]
    assert sorted(owned) == sorted(moving)


def test_mjcf_connects_are_ball_closures_of_three_legs():
    """The MJCF 3-RPS: the connect equalities are the closures (balls, as MuJoCo's connect is), each leg
    the hinge and slide of its connect's body1, from the world to the free platform."""
    path = MODELS / "three_rps.mjcf.xml"
    root = etree.parse(str(path)).getroot()
    connects = root.findall("equality/connect")
    free = [b.get("name") for b in root.iter("body") if b.find("freejoint") is not None]
    mech = pm2e_pin.load_mechanism(path)
    assert sorted(mech.bodies) == sorted(["world"] + free)
    assert [(c.name, c.kind) for c in mech.closures] == [(c.get("name"), "ball") for c in connects]
    for el, chain in zip(connects, mech.chains):
        body = root.find(f".//body[@name='{el.get('body1')}']")
        path = [*reversed(list(body.iterancestors("body"))), body]
        joints = [j.get("name") for b in path for j in b.findall("joint")]
        assert chain.name == el.get("name") and [j.name for j in chain.joints] == joints
        assert (chain.start, chain.end) == ("world", el.get("body2")) and chain.pair_dofs == 3


def test_gepetto_closed_loops_and_the_cut():
    """The Gepetto 3-RPS: each closed_loop pair of robot.yaml a ball closure ('3d') named after its
    frames, and the leg carrying the platform cut into a weld; the motors of name_mot actuated."""
    info = yaml.safe_load((MODELS / "three_rps_gepetto" / "robot.yaml").read_text())
    mech = pm2e_pin.load_mechanism(MODELS / "three_rps_gepetto.pm2e.xml")
    kinds = {"3d": "ball", "6d": "weld"}
    expected = [(f"{a}__{b}", kinds[t]) for (a, b), t in zip(info["closed_loop"], info["type"])]
    closures = [(c.name, c.kind) for c in mech.closures]
    assert closures[1:] == expected and closures[0][1] == "weld" and closures[0][0].endswith("__pm2e_cut")
    assert len(mech.chains) == 3 and {c.start for c in mech.chains} == {"base"}
    assert sorted(j.name for j in mech.joints if j.role.role == "actuated") == sorted(info["name_mot"])


def mini(tmp_path, old, new):
    path = tmp_path / "m.urdf"
    path.write_text(MINI.replace(old, new))
    return path


def test_a_loop_between_moving_links_has_no_legs_and_says_why(tmp_path):
    mech = pm2e_pin.load_mechanism(mini(tmp_path, 'to="ee_a"', 'to="l1"'))
    assert not mech.has_legs
    assert mech.legs_problem.startswith("both 'tip' and 'l1' sit behind moving joints")
    assert list(mech.ignored_closures) == ["leg"]  # it closes on itself, away from the end-effector
    with pytest.raises(ModelError, match=r"m\.urdf: thesis loading: needs the mechanism as legs .*: both 'tip'"):
        mech.require_legs("thesis loading")


@pytest.mark.parametrize("old, new, problem", [
    ('<pm2e:joint name="j1" role="zero_stiffness"/>', "",
     '<joint name="j1">: has no role: add <pm2e:joint name="j1" role="..."/>'),
    ('<pm2e:joint name="j1" role="zero_stiffness"/>',
     '<pm2e:joint name="j1" role="zero_stiffness"/><pm2e:joint name="jx" role="zero_stiffness"/>',
     "<pm2e:joint name=\"jx\">: joint 'jx' is not a joint of the URDF"),
    ('link="tip" to="ee_a"', 'link="nowhere" to="ee_a"', "link 'nowhere' is not a link of the URDF"),
    ('link="tip" to="ee_a"', 'link="ee_a" to="ee"', "no joint between 'ee_a' and 'ee': nothing to close"),
])
def test_inconsistent_topology_is_refused_by_name(tmp_path, old, new, problem):
    with pytest.raises(ModelError) as exc:
        pm2e_pin.load_mechanism(mini(tmp_path, old, new))
    msg = str(exc.value)
    assert msg.startswith(str(tmp_path / "m.urdf") + ": ") and problem in msg and "\n" not in msg
