"""Metrics of K (pm2e_pin.studies.metrics) against hand computation on matrices whose answers are known."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pm2e_pin.labelled import axes_for
from pm2e_pin.studies.metrics import MetricError, parse_metric, split_metrics

PLANAR = axes_for(True)  # rz x y
SPATIAL = axes_for(False)  # rx ry rz x y z
PM2E = axes_for(True, "e1.") + axes_for(True, "e2.")


def rotation(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def planar_K(k_rot, k1, k2, angle=0.3, coupling=0.0):
    """rz x y with translational eigenvalues k1, k2 along directions turned by ``angle``."""
    K = np.zeros((3, 3))
    K[0, 0] = k_rot
    R = rotation(angle)
    K[1:, 1:] = R @ np.diag([k1, k2]) @ R.T
    K[0, 1:] = K[1:, 0] = coupling
    return K


def value(name, K, axes=PLANAR, pm2e=False, length=1.0):
    return float(parse_metric(name, axes, pm2e, length).values(np.asarray(K)[None], axes)[0])


def test_translational_and_rotational_eigenvalues():
    K = planar_K(0.5, 120.0, 300.0)
    assert value("kmin-trans", K) == pytest.approx(120.0, rel=1e-14)
    assert value("kmax-trans", K) == pytest.approx(300.0, rel=1e-14)
    assert value("kmin-rot", K) == value("kmax-rot", K) == pytest.approx(0.5, rel=1e-14)
    assert value("cond-trans", K) == pytest.approx(2.5, rel=1e-14)
    assert value("cond-rot", K) == 1.0


def test_an_asymmetric_block_uses_its_symmetric_part():
    """x^T K x sees only the symmetric part: K = S + A with A antisymmetric has S's eigenvalues."""
    K = planar_K(1.0, 100.0, 200.0, angle=0.0)
    K[1, 2], K[2, 1] = 30.0, -30.0
    assert value("kmin-trans", K) == pytest.approx(100.0) and value("kmax-trans", K) == pytest.approx(200.0)


def test_the_condition_number_scales_rotations_by_the_size():
    """diag(k_r, k_x, k_y) with rotations scaled by L: D K D = diag(k_r / L^2, k_x, k_y)."""
    K = np.diag([2.0, 100.0, 400.0])
    L = 0.1
    assert value("cond", K, length=L) == pytest.approx(400.0 / 100.0, rel=1e-14)  # 2 / 0.01 = 200 lies between
    assert value("cond", np.diag([0.02, 100.0, 400.0]), length=L) == pytest.approx(400.0 / 2.0, rel=1e-14)
    # the same K in mm (and N/mm, N mm/rad) gives the same number
    mm = np.diag([0.02 * 1e3, 100.0 * 1e-3, 400.0 * 1e-3])
    assert value("cond", mm, length=L * 1e3) == pytest.approx(400.0 / 2.0, rel=1e-12)
    assert math.isinf(value("cond", np.diag([1.0, 0.0, 3.0])))


def test_compliance_along_a_direction():
    K = planar_K(0.5, 120.0, 300.0, angle=0.0)
    assert value("compliance-along=fx", K) == pytest.approx(1 / 120.0, rel=1e-14)
    assert value("compliance-along=fy", K) == pytest.approx(1 / 300.0, rel=1e-14)
    assert value("compliance-along=mz", K) == pytest.approx(2.0, rel=1e-14)
    # along (1, 1)/sqrt 2: (1/120 + 1/300) / 2
    assert value("compliance-along=fx:1,fy:1", K) == pytest.approx((1 / 120 + 1 / 300) / 2, rel=1e-14)
    assert parse_metric("compliance-along=fx", PLANAR, False).unit == "m/N"
    assert parse_metric("compliance-along=mz", PLANAR, False).unit == "rad/(N m)"


def test_deflection_under_a_load():
    K = np.diag([4.0, 100.0, 50.0])
    # dx = K^-1 w: (0.25 * 0.5 rad, 1/100 m, -2/50 m)
    assert value("deflection:fx=1,fy=-2,mz=0.5", K) == pytest.approx(math.hypot(0.01, 0.04), rel=1e-14)
    assert value("deflection-rot:fx=1,fy=-2,mz=0.5", K) == pytest.approx(0.125, rel=1e-14)
    spatial = np.diag([1.0, 2.0, 4.0, 10.0, 20.0, 40.0])
    assert value("deflection:fz=-2,mx=1", spatial, SPATIAL) == pytest.approx(0.05, rel=1e-14)
    assert value("deflection-rot:fz=-2,mx=1", spatial, SPATIAL) == pytest.approx(1.0, rel=1e-14)


@pytest.mark.parametrize("weight", [1e-300, 1e-200, 1.0, 1e155, 1e300])
def test_a_direction_is_scaled_to_unit_before_it_is_squared(weight):
    """compliance-along=fx:W is a direction: the same compliance for any weight W (1e155 squared
    overflows, 1e-200 squared underflows, neither may show)."""
    K = planar_K(0.5, 120.0, 300.0, angle=0.0)
    with np.errstate(all="raise"):  # no RuntimeWarning either
        assert value(f"compliance-along=fx:{weight:g}", K) == pytest.approx(1 / 120.0, rel=1e-14)
        assert value(f"compliance-along=fx:{weight:g},fy:{weight:g}", K) == pytest.approx((1 / 120 + 1 / 300) / 2,
                                                                                         rel=1e-14)


@pytest.mark.parametrize("load", [1e-300, 1e-200, 1.0, 1e160, 1e300])
def test_a_deflection_is_linear_in_its_load_up_to_the_largest_float(load):
    """deflection:fx=F is F / 120 m for K = 120 N/m along x: 8.3e157 m for 1e160 N, 8.3e-203 m for 1e-200 N."""
    K = planar_K(0.5, 120.0, 300.0, angle=0.0)
    with np.errstate(all="raise"):
        assert value(f"deflection:fx={load:g}", K) == pytest.approx(load / 120.0, rel=1e-14)
        assert value(f"deflection:fx={load:g},fy={-load:g}", K) == pytest.approx(load * math.hypot(1 / 120, 1 / 300),
                                                                                rel=1e-14)


@pytest.mark.parametrize("load, problem", [
    ("fx=1e308", r"the deflection overflows a float \(beyond 1.8e\+308 m\) at 1 of 1 poses"),
    ("fx=1e-307", r"the deflection is below the smallest normal float \(2.23e-308 m\) at 1 of 1 poses"),
])
def test_a_deflection_beyond_the_floats_is_refused_by_name(load, problem):
    K = np.diag([1.0, 1e-3, 1e3])  # 1000 m/N along x, 1e-3 m/N along y
    spec = f"deflection:{load}" if "e308" in load else f"deflection:fy={load[3:]}"
    with pytest.raises(MetricError, match=rf"--metric: '{spec}': {problem}"):
        value(spec, K)


def test_the_mean_of_values_near_the_largest_float_does_not_overflow():
    from pm2e_pin.studies.metrics import finite_mean
    v = np.array([1e308, 1.5e308, np.nan, np.inf, 1.2e308])
    assert finite_mean(v) == pytest.approx(1.2333333333333333e308, rel=1e-14)
    assert finite_mean(np.array([0.0, 0.0])) == 0.0 and math.isnan(finite_mean(np.array([np.nan])))


def test_a_free_direction_gives_no_value_where_the_load_reaches_it():
    """A singular K (a free rotation): loads that do not reach it have their compliance, others none."""
    K = np.diag([0.0, 100.0, 50.0])
    assert value("compliance-along=fx", K) == pytest.approx(0.01, rel=1e-14)
    assert math.isinf(value("compliance-along=mz", K))
    assert math.isinf(value("deflection:fx=1,mz=0.1", K))


def test_any_entry_of_K_with_its_unit():
    K = planar_K(0.5, 120.0, 300.0, coupling=2.0)
    m = parse_metric("K[rz,x]", PLANAR, False)
    assert m.unit == "N m/m" and value("K[rz,x]", K) == K[0, 1]
    assert parse_metric("K[x,x]", PLANAR, False).unit == "N/m"


def test_pm2e_blocks_per_end_effector_and_for_the_relative_motion():
    """Two end-effectors on springs k_a (each to ground) and k_c (between them), along x:
    K = [[k_a + k_c, -k_c], [-k_c, k_a + k_c]]. EE1's block: k_a + k_c. The relative stiffness
    under equal and opposite forces: 1 / ((D K^-1 D^T)) = k_a / 2 + k_c."""
    ka, kc = 30.0, 70.0
    K = np.zeros((6, 6))
    for i, j in ((1, 1), (4, 4)):
        K[i, j] = ka + kc
    K[1, 4] = K[4, 1] = -kc
    for i in (0, 2, 3, 5):  # rz, y: stiff and uncoupled
        K[i, i] = 1000.0
    assert value("e1.kmin-trans", K, PM2E, True) == pytest.approx(ka + kc)
    assert value("e2.kmin-trans", K, PM2E, True) == pytest.approx(ka + kc)
    assert value("rel.kmin-trans", K, PM2E, True) == pytest.approx(ka / 2 + kc, rel=1e-12)
    assert value("rel.kmax-trans", K, PM2E, True) == pytest.approx(500.0, rel=1e-12)  # y: 1000 / 2
    assert value("compliance-along=e1.fx", K, PM2E, True) == pytest.approx((ka + kc) / ((ka + kc) ** 2 - kc ** 2))
    # deflection: the larger of the two end-effectors' translations; e2.: EE2's
    d = np.linalg.solve(K, np.array([0, 1.0, 0, 0, 0, 0]))
    assert value("deflection:e1.fx=1", K, PM2E, True) == pytest.approx(max(abs(d[1]), abs(d[4])))
    assert value("e2.deflection:e1.fx=1", K, PM2E, True) == pytest.approx(abs(d[4]))


@pytest.mark.parametrize("name, axes, pm2e, problem", [
    ("kmin-tran", PLANAR, False, "unknown metric 'kmin-tran' (did you mean kmin-trans"),
    ("kmin-trans", PM2E, True, "e1.kmin-trans, e2.kmin-trans or rel.kmin-trans"),
    ("e1.cond", PLANAR, False, "names an end-effector of a PM2E"),
    ("K[x,z]", PLANAR, False, "among rz x y"),
    ("compliance-along=fz", PLANAR, False, "no axis for 'fz'"),
    ("compliance-along=fx,mz", PLANAR, False, "forces or of moments, not both"),
    ("compliance-along=fx", PM2E, True, "e1.fx, e2.fx"),
    ("deflection:fx=inf", PLANAR, False, "not finite"),
    ("deflection", PLANAR, False, "give deflection:fx=1"),
    ("kmin-rot", ("x", "y"), False, "no rotational directions"),
])
def test_bad_metric_names_say_what_is_wrong(name, axes, pm2e, problem):
    names = split_metrics(name)
    with pytest.raises(MetricError) as exc:
        for n in names:
            parse_metric(n, axes, pm2e)
    assert problem in str(exc.value)


def test_metric_lists_split_at_the_commas_that_start_a_metric():
    assert split_metrics("kmin-trans,cond,deflection:fx=1,fz=-2,K[x,y],compliance-along=fx:1,fy:1,kmax-rot") == [
        "kmin-trans", "cond", "deflection:fx=1,fz=-2", "K[x,y]", "compliance-along=fx:1,fy:1", "kmax-rot"]
