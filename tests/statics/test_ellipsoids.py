"""Stiffness ellipsoids: eigen-decomposition of K's translational and rotational blocks."""
from __future__ import annotations

import numpy as np
import pytest

import pm2e_pin
from pm2e_pin.statics.ellipsoids import stiffness_ellipsoids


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


def test_pm2e_ellipsoids_come_from_each_end_effectors_diagonal_block(mech_IV):
    K = pm2e_pin.stiffness(mech_IV, pm2e_pin.assemble(mech_IV, "IV-c")).K  # 12x12, e1.* e2.*
    for prefix in ("e1.", "e2."):
        for e, names in zip(stiffness_ellipsoids(K, prefix), (("x", "y", "z"), ("rx", "ry", "rz"))):
            B = block(K, [prefix + n for n in names])
            np.testing.assert_allclose(e.axes @ np.diag(e.values) @ e.axes.T, (B + B.T) / 2,
                                       atol=1e-9 * abs(B).max())
    other = block(K, ["e1.x", "e2.x"])
    assert abs(other[0, 1]) > 0  # the coupling block exists, and is not part of either ellipsoid


def test_with_the_mechanism_size_rounding_noise_is_zero(mech_III):
    """Mechanism III's ee2 rotation is free (K's e2.rz row and column are rounding noise)."""
    K = pm2e_pin.stiffness(mech_III, pm2e_pin.assemble(mech_III, "III-a")).K
    assert 0 < abs(K["e2.rz", "e2.rz"]) < 1e-12
    _, rot = stiffness_ellipsoids(K, "e2.")
    assert rot.values[rot.values != 0].size == 1  # noise kept without the size
    _, rot = stiffness_ellipsoids(K, "e2.", length=0.2)
    assert not np.any(rot.values)
    trans, rot1 = stiffness_ellipsoids(K, "e1.", length=0.2)
    assert rot1.values[rot1.values != 0] == pytest.approx([K["e1.rz", "e1.rz"]])
    np.testing.assert_allclose(sorted(trans.values[trans.values != 0]),
                               np.linalg.eigvalsh(block(K, ["e1.x", "e1.y"])))
