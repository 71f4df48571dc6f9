"""statics/closures.py: the elastic model's closures are the file's loops (welds for weld and planar
loops, points for ball and point loops, with the rows each constrains, on the chain each closes), and
each is closed (its residual zero) at every assembled named pose."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import MODELS

import pm2e_pin
from pm2e_pin.statics.closures import POINT_ROWS
from pm2e_pin.statics.deformed import deformed_kinematics, rigid_data
from pm2e_pin.statics.elastic import elastic_model, rigid_states

ROWS = {("weld", False): (0, 1, 2, 3, 4, 5), ("planar", True): (2, 3, 4), ("weld", True): (2, 3, 4),
        ("ball", False): (3, 4, 5), ("point", True): (3, 4)}
KIND = {"weld": "weld", "planar": "weld", "ball": "point", "point": "point"}


@pytest.mark.parametrize("model", ["mechanism_I.urdf", "mechanism_II.urdf", "mechanism_III.urdf", "mechanism_IV.urdf",
                                   "griffis_duffy_6ups.urdf", "three_rps.mjcf.xml", "three_rps_gepetto.pm2e.xml"])
def test_closures_are_the_loops_and_closed_at_the_poses(model):
    mech = pm2e_pin.load_mechanism(MODELS / model)
    em = elastic_model(mech)
    loops = [c for c in em.closures if c.kind != "coupling" and c.target is None]
    assert [c.name for c in loops] == [c.name for c in mech.closures]
    chain_index = {c.name: i for i, c in enumerate(mech.chains)}
    for cl, declared in zip(loops, mech.closures):
        assert cl.kind == KIND[declared.kind]
        assert cl.rows == ROWS[(declared.kind, mech.planar)]
        if cl.kind == "point":
            assert cl.rows == POINT_ROWS[mech.planar]
        assert {cl.a, cl.b} == {declared.frame_a, declared.frame_b}
        assert cl.chain == chain_index.get(cl.name, -1)
    cfgs = [pm2e_pin.assemble(mech, p) for p in mech.poses]
    state = rigid_states(em, cfgs)
    kin = deformed_kinematics(em, state, rigid_data(em, state.q, pin.Data(mech.model)))
    for i, cl in enumerate(em.closures):
        if cl.kind == "coupling":
            continue
        residual = np.abs(kin.closures[:, i, list(cl.rows)]).max()
        assert residual < 1e-12, (cl.name, residual)  # measured: below 5e-14 (the assembly's tolerance)
        if cl.kind == "point":  # its two frames' origins meet
            assert np.abs(kin.points[:, i, 0] - kin.points[:, i, 1])[:, [r - 3 for r in cl.rows]].max() < 1e-12


def test_an_element_deformation_opens_its_legs_closure():
    """Mechanism II with one element of leg1 deformed: leg1's closure opens, the others stay closed."""
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_II.urdf")
    em = elastic_model(mech)
    state = rigid_states(em, [pm2e_pin.assemble(mech, "II-a")])
    first = next(i for i, e in enumerate(em.elements) if e.element.chain == "leg1")
    start = sum(e.size for e in em.elements[:first])
    eta = state.eta.copy()
    eta[0, start] = 1e-3
    moved = type(state)(state.q, eta, state.lam, state.targets)
    kin = deformed_kinematics(em, moved, rigid_data(em, state.q, pin.Data(mech.model)))
    opened = {cl.name: float(np.abs(kin.closures[0, i, list(cl.rows)]).max()) for i, cl in enumerate(em.closures)}
    assert opened["leg1"] > 1e-5 and opened["leg2"] < 1e-12 and opened["leg3"] < 1e-12, opened
