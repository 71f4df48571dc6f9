"""MJCF fixed tendons and actuators as the springs they are at a static pose
(pm2e_pin.formats.mjcf_actuators), against what ``mujoco`` compiles of the same small file: each
tendon's terms, stiffness and rest length (tendon_stiffness, tendon_lengthspring, springref included);
each actuator's stiffness on its joint or tendon, MuJoCo's -biasprm[1] gear^2 (kp of a position servo,
a general actuator's bias, through the default classes) and MuJoCo's -d force/d length; the refusals."""
from __future__ import annotations

import mujoco
import numpy as np
import pytest
from lxml import etree

from pm2e_pin.errors import ModelError
from pm2e_pin.formats.mjcf_actuators import read_actuators, read_tendons, section_elements
from pm2e_pin.formats.mjcf_compiler import Defaults, read_compiler
from pm2e_pin.formats.mjcf_tree import read_tree

PATH = "a.xml"
BODIES = """<worldbody>
    <body name="b1"><geom size="0.05"/><joint name="j1" springref="10" stiffness="2"/>
      <body name="b2" pos="0 0 0.2"><geom size="0.05"/><joint name="j2" springref="-20"/>
        <body name="b3" pos="0 0 0.2"><geom size="0.05"/><joint name="s3" type="slide" springref="0.05"/>
          <site name="tip"/><site name="tip2" pos="0 0.1 0"/>
          <body name="b4" pos="0 0 0.2"><geom size="0.05"/><joint name="ball" type="ball"/></body>
        </body>
      </body>
    </body>
  </worldbody>"""
MODEL = f"""<mujoco>
  <default>
    <position kp="40"/>
    <tendon stiffness="3"/>
    <default class="stiff">
      <position kp="90" gear="2"/>
      <general biastype="affine" biasprm="0 -7 0" gear="1.5"/>
    </default>
  </default>
  {BODIES}
  <tendon>
    <fixed name="sum"><joint joint="j1" coef="1"/><joint joint="j2" coef="1"/></fixed>
    <fixed name="pair" stiffness="11" springlength="0.4"><joint joint="j1" coef="0.5"/>
      <joint joint="s3" coef="-2"/></fixed>
    <fixed name="free" stiffness="0"><joint joint="j2" coef="3"/></fixed>
    <spatial name="cable" stiffness="0"><site site="tip"/><site site="tip2"/></spatial>
  </tendon>
  <actuator>
    <motor name="m1" joint="j1" gear="5"/>
    <position name="p_main" joint="j2"/>
    <position name="p_own" joint="s3" kp="250" gear="0.5"/>
    <position name="p_class" class="stiff" joint="j1"/>
    <general name="g_class" class="stiff" tendon="sum"/>
    <general name="g_plain" joint="j2"/>
    <velocity name="v1" joint="j2" kv="4"/>
    <intvelocity name="iv" joint="j2" kp="6"/>
    <damper name="d1" joint="j2" kv="2" ctrlrange="0 1"/>
    <cylinder name="c1" joint="j1" area="0.01" bias="0 -300 0"/>
    <position tendon="pair" kp="13"/>
  </actuator>
</mujoco>"""


def read(text: str):
    doc = etree.fromstring(text)
    defaults = Defaults(doc)
    tree = read_tree(doc, read_compiler(doc, PATH), defaults, PATH)
    fixed, spatial = read_tendons(doc, tree, defaults, PATH)
    return doc, tree, fixed, spatial, read_actuators(doc, tree, fixed, spatial, defaults, PATH)


@pytest.fixture(scope="module")
def model():
    return read(MODEL), mujoco.MjModel.from_xml_string(MODEL)


def test_fixed_tendons_are_mujocos_terms_stiffness_and_rest_length(model):
    (_, _, fixed, spatial, _), mj = model
    assert list(fixed) == ["sum", "pair", "free"] and list(spatial) == ["cable"]
    for name, t in fixed.items():
        i = mj.tendon(name).id
        adr, num = mj.tendon_adr[i], mj.tendon_num[i]
        assert [mj.joint(mj.wrap_objid[k]).name for k in range(adr, adr + num)] == [j for j, _ in t.terms]
        assert np.abs(np.array([c for _, c in t.terms]) - mj.wrap_prm[adr:adr + num]).max() < 1e-15
        assert t.stiffness == pytest.approx(mj.tendon_stiffness[i], rel=1e-15, abs=0), name
        # the rest: springlength, else MuJoCo's length at the joints' springref (10 - 20 deg for 'sum')
        assert t.rest == pytest.approx(mj.tendon_lengthspring[i][0], rel=1e-12), name
    assert fixed["sum"].stiffness == 3.0 and fixed["sum"].rest == pytest.approx(np.radians(-10), rel=1e-12)


def test_an_actuators_spring_is_mujocos_bias_stiffness_times_gear_squared(model):
    (_, _, _, _, actuators), mj = model
    assert [a.name for a in actuators] == [mj.actuator(i).name or f"actuator{i}" for i in range(mj.nu)]
    for i, a in enumerate(actuators):
        affine = mj.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_AFFINE
        want = -mj.actuator_biasprm[i][1] * mj.actuator_gear[i][0] ** 2 if affine else 0.0
        assert a.stiffness == pytest.approx(want, rel=1e-12, abs=1e-300), a.name
        target = mj.actuator_trnid[i][0]
        if mj.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT:
            assert (a.joint, a.tendon) == (mj.joint(target).name, None)
        else:
            assert (a.joint, a.tendon) == (None, mj.tendon(target).name)
    k = {a.name: a.stiffness for a in actuators}
    # position kp from main (40), the element's own (250 * 0.5^2), the class's (kp 90, and gear 1.5: the
    # class has one actuator default, its <general> written after its <position> sets the gear); general's bias
    assert (k["p_main"], k["p_own"]) == (40.0, 62.5)
    assert (k["p_class"], k["g_class"]) == (pytest.approx(90 * 1.5 ** 2), pytest.approx(7 * 1.5 ** 2))
    assert (k["m1"], k["v1"], k["d1"]) == (0.0, 0.0, 0.0) and k["iv"] == 6.0
    assert k["g_plain"] == 40.0  # main's one actuator default (its <position kp=40>) is a plain <general>'s
    assert k["c1"] == 300.0


def test_the_springs_are_mujocos_actuator_stiffness_by_finite_differences(model):
    """-d qfrc_actuator / d qpos at ctrl = 0 (central differences, h = 1e-6), joint by joint: the sum of
    the actuators' springs on each joint, gear^2 included (tendon 'sum': its coefs are 1)."""
    (_, tree, fixed, _, actuators), mj = model
    d = mujoco.MjData(mj)
    rng = np.random.default_rng(1)
    dofs = {mj.joint(i).name: mj.jnt_dofadr[i] for i in range(mj.njnt) if mj.jnt_type[i] != mujoco.mjtJoint.mjJNT_BALL}
    for _ in range(3):
        qpos = mj.qpos0.copy()
        qpos[:3] = rng.uniform(-0.5, 0.5, 3)
        K = np.zeros((mj.nv, mj.nv))
        for a in actuators:
            c = np.zeros(mj.nv)
            for joint, coef in ((((a.joint, 1.0),) if a.joint else fixed[a.tendon].terms)):
                c[dofs[joint]] = coef
            K += a.stiffness * np.outer(c, c)
        K_mj = np.zeros_like(K)
        for joint, dof in dofs.items():
            f = []
            for h in (1e-6, -1e-6):
                d.qpos[:] = qpos
                d.qpos[mj.jnt_qposadr[mj.joint(joint).id]] += h
                d.qvel[:] = 0
                mujoco.mj_forward(mj, d)
                f.append(d.qfrc_actuator.copy())
            K_mj[:, dof] = -(f[0] - f[1]) / 2e-6
        # measured: 2e-8 of 1e3 (the differences' rounding)
        assert np.abs(K - K_mj).max() < 1e-6 * np.abs(K_mj).max()


def test_section_elements_leave_comments_out_and_add_up_sections():
    doc = etree.fromstring("<mujoco><actuator><!-- c --><motor joint='a'/></actuator>"
                           "<actuator><position joint='b'/></actuator></mujoco>")
    assert [el.tag for el in section_elements(doc, "actuator")] == ["motor", "position"]


def refused(tendons: str = "", actuators: str = "") -> str:
    text = f"<mujoco>{BODIES}<tendon>{tendons}</tendon><actuator>\n{actuators}</actuator></mujoco>"
    with pytest.raises(ModelError) as err:
        read(text)
    return str(err.value)


@pytest.mark.parametrize("actuator, problem", [
    ('<muscle joint="j1"/>', "a muscle actuator: not supported"),
    ('<adhesion body="b1"/>', "a adhesion actuator: not supported"),
    ('<motor site="tip"/>', "an actuator on a site: pm2e-pin reads actuators that act on a joint or a fixed tendon"),
    ('<motor/>', "an actuator without joint="),
    ('<motor joint="nope"/>', "acts on joint 'nope', which the model does not have"),
    ('<motor joint="ball"/>', "acts on ball joint 'ball': pm2e-pin reads actuators on hinge and slide joints"),
    ('<motor tendon="nope"/>', "acts on tendon 'nope', which the model does not have"),
    ('<general joint="j1" gaintype="affine" gainprm="1 2 0"/>', "a gain that varies with the length"),
    ('<general joint="j1" biastype="affine" biasprm="0 5 0"/>', "biasprm[1]=5 > 0: a negative stiffness"),
    ('<general joint="j1" gaintype="muscle"/>', "gaintype 'muscle', biastype 'none'")])
def test_an_actuator_that_is_not_a_spring_on_a_joint_or_tendon_is_refused_by_name(actuator, problem):
    message = refused(actuators=actuator)
    assert message.startswith(f"{PATH}: line ") and problem in message


def test_an_actuator_on_a_spatial_tendon_is_refused():
    message = refused('<spatial name="c"><site site="tip"/><site site="tip2"/></spatial>', '<motor tendon="c"/>')
    assert "acts on tendon 'c', a spatial tendon: not supported" in message


@pytest.mark.parametrize("tendon, problem", [
    ('<fixed name="t"/>', "a fixed tendon without joints (MuJoCo refuses it too)"),
    ('<fixed name="t"><joint joint="ball" coef="1"/></fixed>', "joint='ball' is not a hinge or slide joint"),
    ('<fixed name="t"><joint joint="j1"/></fixed>', "missing attribute 'coef' (MuJoCo requires it)"),
    ('<fixed name="t" stiffness="-1"><joint joint="j1" coef="1"/></fixed>', "stiffness=-1 is negative"),
    ('<fixed name="t" stiffness="1 2"><joint joint="j1" coef="1"/></fixed>', "a nonlinear spring"),
    ('<fixed name="t" stiffness="1" springlength="0 0.1"><joint joint="j1" coef="1"/></fixed>',
     "springlength with two values (a dead band): cannot be represented"),
    ('<spatial name="c" stiffness="5"><site site="tip"/><site site="tip2"/></spatial>',
     "a spatial tendon with stiffness: not supported")])
def test_a_tendon_that_cannot_be_represented_is_refused_by_name(tendon, problem):
    assert problem in refused(tendon)
