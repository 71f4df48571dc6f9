"""statics/limits.py: the notes on joints that an elastic equilibrium takes past their limits (by name,
side and how far), and on locked joints resting on a limit (the lock's reaction and whether the limit
alone would hold); within the limits, no note. Mechanism I with its springs unstressed at I-a and a
load on the platform."""
from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.statics.elastic import elastic_model, rest_array, rest_values, rigid_states
from pm2e_pin.statics.limits import limit_notes
from pm2e_pin.statics.loads import Loads
from pm2e_pin.statics.newton import equilibrium

SOURCE = (MODELS / "mechanism_I.urdf").read_text()
DOWN = Loads({"ee": np.array([0, 0, 0, 0, -0.2, 0])})  # -0.2 N along y at I-a: shortens leg2, lengthens legs 1, 3


def with_limits(tmp_path, limits: dict, replace: tuple = ("", "")):
    """A copy of Mechanism I with the prismatic joints' limits ``name -> (lower, upper)``."""
    text = SOURCE.replace(*replace) if replace[0] else SOURCE
    for name, (lower, upper) in limits.items():
        text, n = re.subn(rf'(<joint name="{name}".*?<limit )lower="0.04" upper="0.3"',
                          lambda m: m.group(1) + f'lower="{lower!r}" upper="{upper!r}"', text, count=1, flags=re.S)
        assert n == 1
    path = tmp_path / "limited.urdf"
    path.write_text(text)
    return pm2e_pin.load_mechanism(path)


def free_equilibrium(mech, loads):
    """The end-effector free under ``loads``, from I-a, the springs at rest there."""
    cfg = pm2e_pin.assemble(mech, "I-a")
    em = elastic_model(mech)
    rest = rest_values(mech, cfg)
    rest.update({n: float(cfg.q[mech.joint(n).idx_q]) for n in rest})
    return equilibrium(em, rigid_states(em, [cfg]), rest_array(em, [rest]), loads, cfg.reference_local,
                       free_ees=True), cfg


@pytest.fixture(scope="module")
def unlimited():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    eq, cfg = free_equilibrium(mech, DOWN)
    q0 = {n: float(cfg.q[mech.joint(n).idx_q]) for n in ("leg1_p", "leg2_p", "leg3_p")}
    q = {n: float(eq.state.q[0, mech.joint(n).idx_q]) for n in q0}
    return mech, eq, q0, q


def test_within_limits_no_note(unlimited):
    mech, eq, q0, q = unlimited
    assert q["leg2_p"] < q0["leg2_p"] - 1e-3 and q["leg1_p"] > q0["leg1_p"] + 1e-4  # the load moves them
    assert limit_notes(mech, eq) == ()


def note_distance(note):
    return float(re.search(r"by ([0-9.e+-]+) m at the equilibrium", note).group(1))


def test_joints_past_their_limits_are_named(unlimited, tmp_path):
    """Limits between the rigid assembly and the loaded equilibrium: leg2_p below its lower limit,
    leg1_p above its upper one, each by what the equilibrium says (3 digits), leg3_p within."""
    _, _, q0, q = unlimited
    lower = q0["leg2_p"] - 0.4 * (q0["leg2_p"] - q["leg2_p"])
    upper = q0["leg1_p"] + 0.5 * (q["leg1_p"] - q0["leg1_p"])
    mech = with_limits(tmp_path, {"leg2_p": (lower, 0.3), "leg1_p": (0.04, upper)})
    eq, _ = free_equilibrium(mech, DOWN)
    notes = limit_notes(mech, eq)
    assert len(notes) == 2, notes
    by_joint = {re.match(r"joint '(\w+)'", n).group(1): n for n in notes}
    assert set(by_joint) == {"leg1_p", "leg2_p"}
    assert f"is past its lower limit {lower:.6g} m" in by_joint["leg2_p"]
    assert f"is past its upper limit {upper:.6g} m" in by_joint["leg1_p"]
    q_eq = {n: float(eq.state.q[0, mech.joint(n).idx_q]) for n in q}
    assert note_distance(by_joint["leg2_p"]) == pytest.approx(lower - q_eq["leg2_p"], rel=1e-2)
    assert note_distance(by_joint["leg1_p"]) == pytest.approx(q_eq["leg1_p"] - upper, rel=1e-2)
    assert all("--lock " + j in by_joint[j] for j in by_joint)


def test_a_locked_joint_on_its_limit_says_whether_the_limit_holds(unlimited, tmp_path):
    """leg2_p locked at its I-a length, its lower limit there: pushed down (the load shortening it) the
    lock's reaction is positive and the limit alone would hold; pulled up, it would not."""
    _, _, q0, _ = unlimited
    locked = ('<pm2e:joint name="leg2_p" role="passive_compliant" stiffness="114.2" rest="0.092" seed="0.12"/>',
              f'<pm2e:joint name="leg2_p" role="locked" seed="{q0["leg2_p"]!r}"/>')
    mech = with_limits(tmp_path, {"leg2_p": (q0["leg2_p"], 0.3)}, locked)
    for sign, verdict in ((1.0, "the limit alone would hold it there"),
                          (-1.0, "the limit alone would not hold it (it would leave the limit)")):
        eq, _ = free_equilibrium(mech, Loads({"ee": sign * DOWN.wrenches["ee"]}))
        (note,) = limit_notes(mech, eq)
        reaction = eq.joint_torques()[0]["leg2_p"]
        assert np.sign(reaction) == sign
        assert note == (f"joint 'leg2_p' (locked) rests on its lower limit {q0['leg2_p']:.6g} m, the lock's "
                        f"reaction {reaction:.3g} N: {verdict}")
