"""viz/parts.py: the stick figure's parts sit where Pinocchio places the named frames of the assembled
configuration (a fresh forward kinematics of its q, not the package's own data): links between joint
centres, joint markers along the joint axes, the base through the legs' first joints, the end-effector
group at its frame; the scene records them as given."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.viz import parts as P
from pm2e_pin.viz.scene import Scene

#: a planar PM, a spatial one, one with ball closures and a planar one with point closures
MODELS = ["mechanism_I.urdf", "griffis_duffy_6ups.urdf", "three_rps.urdf", "five_bar.urdf"]


@pytest.fixture(scope="module", params=MODELS)
def placed(request):
    """(mechanism, its home configuration, Pinocchio's data of a fresh forward kinematics of its q)."""
    mech = pm2e_pin.load_mechanism(model_path(request.param))
    cfg = pm2e_pin.assemble(mech, mech.home_pose)
    data = mech.model.createData()
    pin.forwardKinematics(mech.model, data, cfg.q)
    pin.updateFramePlacements(mech.model, data)
    pin.computeJointJacobians(mech.model, data, cfg.q)
    return mech, cfg, data


def _frame(mech, data, name: str) -> pin.SE3:
    return data.oMf[mech.model.getFrameId(name)]


def _ends(T):
    """The two ends of a unit segment (axis y, centred) placed by T."""
    return T[:3, 3] - T[:3, 1] / 2, T[:3, 3] + T[:3, 1] / 2


def test_links_join_the_joint_centres_and_the_tip_frame(placed):
    mech, cfg, data = placed
    size, _ = P.extent(mech, cfg)
    drawn = P.mechanism_parts(mech, cfg, size)
    for chain in mech.chains:
        pts = [data.oMi[j.joint_id].translation for j in chain.joints]
        pts.append(_frame(mech, data, mech.model.frames[chain.tip_frame].name).translation)
        links = sorted(k for k in range(len(chain.joints)) if f"chains/{chain.name}/link{k}" in drawn)
        # every link of non-zero length is drawn (a spherical joint's three revolutes share a centre)
        assert links == [k for k in range(len(pts) - 1) if np.linalg.norm(pts[k + 1] - pts[k]) > 1e-6 * size]
        for k in links:
            a, b = _ends(drawn[f"chains/{chain.name}/link{k}"].transform)
            assert np.abs(a - pts[k]).max() < 1e-15 and np.abs(b - pts[k + 1]).max() < 1e-15  # measured <= 2.8e-17


def test_joint_markers_lie_along_the_joint_axes_in_their_role_colour(placed):
    mech, cfg, data = placed
    size, _ = P.extent(mech, cfg)
    drawn = P.mechanism_parts(mech, cfg, size)
    for chain in mech.chains:
        for j in chain.joints:
            part = drawn[f"joints/{j.name}"]
            J = pin.getJointJacobian(mech.model, data, j.joint_id, pin.LOCAL_WORLD_ALIGNED)
            axis = J[3:, mech.model.joints[j.joint_id].idx_v] if j.kind == "revolute" else \
                J[:3, mech.model.joints[j.joint_id].idx_v]
            y = part.transform[:3, 1]
            assert np.linalg.norm(np.cross(y, axis / np.linalg.norm(axis))) < 1e-15  # measured 0
            if j.kind == "revolute":
                assert np.abs(part.transform[:3, 3] - data.oMi[j.joint_id].translation).max() < 1e-15
            assert part.material.color == P.ROLE_COLORS[j.role.role]


def test_the_base_ring_passes_through_the_legs_first_joints(placed):
    mech, cfg, data = placed
    size, _ = P.extent(mech, cfg)
    drawn = P.mechanism_parts(mech, cfg, size)
    first = [(data.oMi[mech.model.parents[c.base_joint.joint_id]] * mech.model.jointPlacements[
        c.base_joint.joint_id]).translation for c in mech.chains if P.is_leg(mech, c)]
    mounts = [drawn[n].transform[:3, 3] for n in sorted(drawn) if n.startswith("base/mount")]
    distinct = [p for k, p in enumerate(first) if all(np.linalg.norm(p - q) > 1e-6 * size for q in first[:k])]
    assert len(mounts) == len(distinct) >= 2
    for p, q in zip(mounts, distinct):
        assert np.abs(p - q).max() < 1e-15
    assert not any(part.moves for n, part in drawn.items() if n.startswith("base/"))


def test_the_end_effector_group_is_at_its_frame_and_its_outline_through_the_attachments(placed):
    mech, cfg, data = placed
    size, _ = P.extent(mech, cfg)
    for name, ee in mech.end_effectors.items():
        drawn = P.ee_parts(mech, cfg, ee, size, P.EE, 1.0)
        M = _frame(mech, data, ee.link)
        T = drawn[f"ee/{name}"].transform
        assert np.abs(T - M.homogeneous).max() < 1e-15  # measured <= 5.6e-17
        ref = drawn[f"ee/{name}/reference"].transform[:3, 3]
        assert np.abs(M.act(ref) - cfg.reference_point(name)).max() < 1e-15  # measured 0
        tips = [_frame(mech, data, mech.model.frames[c.tip_frame].name).translation
                for c in mech.chains if c.end == ee.link]
        corners = [M.act(p) for n in sorted(drawn) if n.startswith(f"ee/{name}/edge")
                   for p in _ends(drawn[n].transform)]
        distinct = [p for k, p in enumerate(tips) if all(np.linalg.norm(p - q) > 1e-6 * size for q in tips[:k])]
        assert bool(corners) == (len(distinct) >= 2)  # the five-bar's legs meet at one point: no outline
        for tip in tips if corners else ():  # each chain's tip is a corner of the outline
            assert min(np.linalg.norm(c - tip) for c in corners) < 1e-15  # measured <= 6.9e-18
        for k, axis in enumerate("xyz"):  # the frame's arrows along the EE frame's axes
            shaft = drawn[f"ee/{name}/frame/{axis}_shaft"].transform
            np.testing.assert_allclose(shaft[:3, 1] / np.linalg.norm(shaft[:3, 1]), np.eye(3)[k], atol=1e-15)


def test_closures_are_drawn_at_the_chains_tips(placed):
    mech, cfg, data = placed
    size, _ = P.extent(mech, cfg)
    drawn = P.closure_parts(mech, cfg, size, None, 1.0)
    closed = [c for c in mech.chains if c.pair_dofs]
    assert sorted(drawn) == sorted(f"closures/{c.name}" for c in closed)
    for c in closed:
        part = drawn[f"closures/{c.name}"]
        tip = _frame(mech, data, mech.model.frames[c.tip_frame].name).translation
        assert np.abs(part.transform[:3, 3] - tip).max() < 1e-15
        assert type(part.geometry).__name__ == ("Sphere" if c.pair_dofs == 3 else "Cylinder")


def test_the_extent_is_the_bounding_box_of_the_joints_and_points(placed):
    mech, cfg, data = placed
    size, centre = P.extent(mech, cfg)
    pts = np.array([data.oMi[j.joint_id].translation for c in mech.chains for j in c.joints]
                   + [cfg.reference_point(e) for e in mech.end_effectors])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    assert size == pytest.approx((hi - lo).max(), rel=1e-14) and np.abs(centre - (lo + hi) / 2).max() < 1e-15


def test_add_parts_records_groups_as_transforms_and_shapes_as_objects(placed):
    mech, cfg, _ = placed
    size, _ = P.extent(mech, cfg)
    drawn = P.mechanism_parts(mech, cfg, size)
    scene = Scene()
    P.add_parts(scene, "/meshcat/pm2e", drawn)
    for name, part in drawn.items():
        path = f"/meshcat/pm2e/{name}"
        assert scene.has_object(path) == (part.geometry is not None)
        np.testing.assert_array_equal(scene.transform(path), part.transform)
