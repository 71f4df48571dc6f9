"""Stiffness ellipsoids: eigen-decomposition of K's translational and rotational blocks."""
from __future__ import annotations

import numpy as np

import pm2e_pin
from pm2e_pin.ellipsoids import stiffness_ellipsoids


def block(K, names):
    return np.array([[K[a, b] for b in names] for a in names])


def test_planar_ellipsoids_are_an_ellipse_in_the_plane_and_a_needle_along_z(mech_I):
    K = pm2e_pin.stiffness(mech_I, pm2e_pin.assemble(mech_I, "I-d")).K
    trans, rot = stiffness_ellipsoids(K)
    B = block(K, ("x", "y"))
    np.testing.assert_allclose(sorted(trans.values[trans.values != 0]), np.linalg.eigvalsh((B + B.T) / 2))
    for k in range(3):
        u = trans.axes[:, k]
        if trans.values[k]:
            assert abs(u[2]) < 1e-12
            np.testing.assert_allclose(B @ u[:2], trans.values[k] * u[:2], atol=1e-9 * abs(B).max())
    assert rot.values[rot.values != 0] == [K["rz", "rz"]]
    assert abs(rot.axes[2, np.flatnonzero(rot.values)[0]]) == 1.0
    assert trans.unit == "N/m" and rot.unit == "N m/rad"


def test_spatial_ellipsoids_rebuild_the_symmetric_part_of_each_block(gd_6ups):
    K = pm2e_pin.stiffness(gd_6ups, pm2e_pin.assemble(gd_6ups, "GD"), "exact").K  # rotational block not symmetric
    for e, names in zip(stiffness_ellipsoids(K), (("x", "y", "z"), ("rx", "ry", "rz"))):
        B = block(K, names)
        np.testing.assert_allclose(e.axes @ np.diag(e.values) @ e.axes.T, (B + B.T) / 2, atol=1e-9 * abs(B).max())
        np.testing.assert_allclose(np.linalg.det(e.axes), 1.0)
        np.testing.assert_allclose(e.radii, np.abs(e.values))
