"""One chunk of a map by its route (pm2e_pin.studies.map_routes): the batched route (batched
kinematics and Eq. 2.43 / 6.2) and the per-pose route (the single-pose API) give the same K and q;
every pose is seeded from a solved neighbour; a pose the batched route cannot assemble goes to the
single-pose API, with the reason it gives."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import model_path

import pm2e_pin
from pm2e_pin.statics.options import AnalysisOptions
from pm2e_pin.kinematics.assembly import home_configuration, mechanism_size
from pm2e_pin.studies import map_routes
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.map_chunks import make_chunks
from pm2e_pin.studies.map_routes import BATCHED, PER_POSE, compute_chunk, probe_axes

OPTIONS = AnalysisOptions()  # thesis, at the EE reference points, no loads

GRIDS = {  # model: grid, fixed coordinates
    "mechanism_I.urdf": ("x=0.12:0.24:5,y=0.10:0.20:4", "rz=0.1"),
    "griffis_duffy_3rpr.urdf": ("x=0.28:0.32:4,y=0.38:0.42:3", None),
    "griffis_duffy_6ups.urdf": ("x=0.08:0.12:4,z=0.11:0.13:3", None),
    "three_rps.urdf": ("z=0.2:0.3:5", None),
    "ur10.pm2e.xml": ("x=0.8:0.9:3,z=0.35:0.45:3", None),
    "mechanism_III.urdf": ("e1.x=0.09:0.11:3,e2.y=0.17:0.19:3", None),
    "mechanism_IV.urdf": ("dx=0.09:0.16:4,z=0.185:0.23:3", None),
}


def one_chunk(mech, grid, route, **options):
    home = home_configuration(mech)
    (job,) = make_chunks(mech, grid, grid.placements(), None, grid.size, route, OPTIONS.replace(**options), home,
                         mechanism_size(mech, home.q), grid.size)
    return job


@pytest.mark.parametrize("model", sorted(GRIDS))
def test_the_batched_and_per_pose_routes_give_the_same_K_and_q(model):
    mech = pm2e_pin.load_mechanism(model_path(model))
    grid = make_grid(mech, *GRIDS[model])
    batched = compute_chunk(one_chunk(mech, grid, "batched"))
    per = compute_chunk(one_chunk(mech, grid, "per-pose"))
    ok = np.isfinite(per.K).all(axis=(1, 2))
    assert ok.sum() >= 3 and np.array_equal(ok, np.isfinite(batched.K).all(axis=(1, 2)))
    assert (batched.routes[ok] == BATCHED).sum() >= ok.sum() - 1 and (per.routes == PER_POSE).all()
    scale = np.abs(per.K[ok]).max()
    dq = batched.q[ok] - per.q[ok]
    dq = (dq + np.pi) % (2 * np.pi) - np.pi  # a revolute joint at +-pi (Mechanism III's leg3_r1) is the same
    # measured over these models: at most 9.0e-14 of max |K|, 1.1e-12 of the wrench, 7.5e-13 in q
    assert np.abs(batched.K[ok] - per.K[ok]).max() <= 1e-12 * scale
    assert np.abs(batched.wrench[ok] - per.wrench[ok]).max() <= 1e-11 * max(1.0, np.abs(per.wrench[ok]).max())
    assert np.abs(dq).max() <= 1e-11
    assert probe_axes(mech) == tuple(pm2e_pin.stiffness(mech, pm2e_pin.assemble(mech, mech.home_pose)).axes)


def test_each_pose_of_the_per_pose_route_starts_from_a_solved_neighbour(mech_I, monkeypatch):
    grid = make_grid(mech_I, "x=0.12:0.24:5,y=0.10:0.20:4", "rz=0.1")
    job = one_chunk(mech_I, grid, "per-pose")
    real, calls = map_routes.assemble, []

    def recorded(mech, pose, start=None, **kw):
        calls.append((pose.ee["ee"].translation.copy(), None if start is None else start.ee["ee"].translation.copy()))
        return real(mech, pose, start=start, **kw)
    monkeypatch.setattr(map_routes, "assemble", recorded)
    out = compute_chunk(job)
    p = job.targets["ee"][1]

    def index(t):
        (k,) = np.flatnonzero(np.abs(p - t).max(axis=1) < 1e-12)
        return k
    assert np.isfinite(out.K).all() and len(calls) == grid.size
    roots = [index(t) for t, s in calls if s is None]
    assert roots == [int(np.argmin(job.steps))]  # one root, the pose nearest the home pose
    for t, s in calls:
        if s is not None:
            assert index(s) in job.neighbours[index(t)]


def test_a_pose_the_batched_route_cannot_assemble_has_the_single_pose_apis_reason(mech_I):
    grid = make_grid(mech_I, "x=0.05:0.31:8,y=0.147:0.5:3", "rz=0")
    out = compute_chunk(one_chunk(mech_I, grid, "batched"))
    bad = [k for k in range(grid.size) if out.reason[k]]
    assert 0 < len(bad) < grid.size and (out.routes[bad] == PER_POSE).all()
    assert np.isnan(out.K[bad]).all() and np.isnan(out.q[bad]).all()
    R, p = grid.placements()["ee"]
    for k in bad:
        with pytest.raises(pm2e_pin.PoseError) as exc:
            pm2e_pin.assemble(mech_I, pm2e_pin.Pose({"ee": pin.SE3(R[k], p[k])}))
        assert out.reason[k] == exc.value.problem and out.reason[k].startswith("unreachable")
    good = [k for k in range(grid.size) if not out.reason[k]]
    assert np.isfinite(out.K[good]).all() and (out.routes[good] != 0).all()


def test_a_singular_pose_goes_to_the_single_pose_api_and_keeps_its_reason(ur10):
    """The UR10 with its wrist straight is singular: the batched analysis hands the pose to the
    single-pose API, whose SingularityError becomes its reason; the poses beside it are analysed."""
    grid = make_grid(ur10, "yaw=-0.01:0.01:3", None, base="wrist-singular")
    out = compute_chunk(one_chunk(ur10, grid, "batched"))
    R, p = grid.placements()["tool"]
    with pytest.raises(pm2e_pin.SingularityError) as exc:
        pm2e_pin.stiffness(ur10, pm2e_pin.assemble(ur10, pm2e_pin.Pose({"tool": pin.SE3(R[1], p[1])})))
    assert out.reason == ["", f"{exc.value.element}: {exc.value.problem}", ""] and out.routes[1] == PER_POSE
    assert np.isnan(out.K[1]).all() and np.isfinite(out.K[[0, 2]]).all()
