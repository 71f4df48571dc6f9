"""``pm2e map``: bad grids and metrics, each one line and exit 2 before anything large is allocated
(the grid's size against the memory budget of docs/maps.md), and metrics that keep their value at
the extremes of the floats."""
from __future__ import annotations

import json

import pytest
from conftest import MODELS
from support import Case, assert_one_line, pm2e

from pm2e_pin.studies import grids

MECH_I = MODELS / "mechanism_I.urdf"
SMALL = "x=0.17:0.19:3,y=0.14:0.15:2"
HUGE = "1" * 5000
TOO_MANY = r"poses would take [\d.,]+ [KMGTPE]iB at \d+ bytes a pose; the limit is [\d.,]+ [KMGTPE]iB \(an eighth of " \
    r"the physical memory, docs/maps.md\): at most [\d,]+ poses$"


def _map(grid, *extra, metric="kmin-trans"):
    return lambda t: ["map", MECH_I, "--grid", grid, "--fixed", "rz=0", "--metric", metric, *extra]


CASES = [
    # ------------------------------------------------------------------ sizes (refused before any allocation)
    Case("size", "10^12 poses", _map("x=0.1:0.2:1000000,y=0.1:0.2:1000000"), 2,
         r"^pm2e: error: --grid: 1,000,000,000,000 " + TOO_MANY),
    Case("size", "one axis of 10^10 points", _map("x=0.1:0.2:10000000000,y=0.1:0.2:3"), 2,
         r"--grid: 30,000,000,000 " + TOO_MANY),
    Case("size", "a product beyond 64-bit integers",
         lambda t: ["map", MECH_I, "--grid", "x=0.1:0.2:10000000,y=0.1:0.2:10000000,rz=0:1:10000000", "--metric",
                    "kmin-trans"], 2, r"--grid: 1\.00e21 " + TOO_MANY),
    Case("size", "N of 33 digits", _map("x=0.1:0.2:100000000000000000000000000000000"), 2,
         r"--grid: x: '0.1:0.2:10000000000000000000000000000\.\.\.': N has 33 digits: more points than any memory "
         r"holds \(at most 30 digits\)$"),
    Case("size", "N of 5000 digits", _map(f"x=0.1:0.2:{HUGE}"), 2,
         r"--grid: x: '0.1:0.2:11111111111111111111111111111\.\.\.': N has 5000 digits"),
    Case("size", "N = 1e23", _map("x=0.1:0.2:1e23,y=0.1:0.2:3"), 2,
         r"--grid: x: '0.1:0.2:1e23': N must be a whole number of points, in digits$"),
    Case("size", "N = 1_000", _map("x=0.1:0.2:1_000"), 2, r"--grid: x: '0.1:0.2:1_000': N must be a whole number"),
    # ------------------------------------------------------------------ ranges beyond the floats
    Case("range", "STOP - START overflows", _map("x=-1e308:1e308:3"), 2,
         r"--grid: x: '-1e308:1e308:3': STOP - START overflows a float \(beyond 1\.8e\+308\)$"),
    Case("range", "a step no float resolves", _map("x=1:1.0000000000000002:3"), 2,
         r"--grid: x: '1:1.0000000000000002:3': the step 1\.11e-16 is below the resolution of a float at 1: the "
         r"points would not be distinct$"),
    Case("range", "a subnormal step", _map("x=0:1e-320:3"), 2,
         r"--grid: x: '0:1e-320:3': the step 5e-321 is below the smallest normal float \(2\.23e-308\)$"),
    # ------------------------------------------------------------------ metrics whose value leaves the floats
    Case("metrics", "a deflection that overflows", _map(SMALL, metric="deflection-rot:mz=1e308"), 2,
         r"--metric: 'deflection-rot:mz=1e308': the deflection overflows a float \(beyond 1\.8e\+308 rad\) at 6 of "
         r"6 poses: give a load of another size$"),
    Case("metrics", "a deflection that underflows", _map(SMALL, metric="deflection:fx=1e-320"), 2,
         r"--metric: 'deflection:fx=1e-320': the deflection is below the smallest normal float \(2\.23e-308 m\) at 6 "
         r"of 6 poses"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)


def test_the_limit_is_an_eighth_of_the_physical_memory(monkeypatch, capfd):
    """On a machine of 4 GiB the limit is 512 MiB: the 3000 x 3000 grid of the issue (9e6 poses of
    Mechanism I) is refused at once, naming the size and the limit; a smaller grid is mapped."""
    pages = {"SC_PHYS_PAGES": 1 << 20, "SC_PAGE_SIZE": 4096}
    monkeypatch.setattr(grids.os, "sysconf", lambda name: pages[name])
    assert grids.memory_budget() == 512 << 20
    code, out, err = pm2e(capfd, "map", MECH_I, "--grid", "x=0.1:0.2:3000,y=0.1:0.2:3000", "--metric", "kmin-trans")
    each = 8 * (3 * 3 + 3 + 16 + 1) + 2 + 8 * (2 + 1)  # n = 3, nq = 16; two coordinates, one metric
    assert code == 2 and err == [f"pm2e: error: --grid: 9,000,000 poses would take {9e6 * each / (1 << 30):.3g} GiB "
                                 f"at {each} bytes a pose; the limit is 512 MiB (an eighth of the physical memory, "
                                 f"docs/maps.md): at most {(512 << 20) // each:,} poses"]
    code, out, err = pm2e(capfd, "map", MECH_I, "--grid", SMALL, "--fixed", "rz=0", "--metric", "kmin-trans")
    assert code == 0, err


def _summary(capfd, metric):
    code, out, err = pm2e(capfd, "map", MECH_I, "--grid", SMALL, "--fixed", "rz=0", "--metric", metric, "--json")
    assert code == 0 and err == [], err
    return json.loads("\n".join(out))["metrics"][metric]


@pytest.mark.parametrize("weight", ["1e155", "1e-200", "1e300"])
def test_a_direction_of_any_size_gives_the_compliance_along_it(capfd, weight):
    """compliance-along=fx:1e155 printed 0 and fx:1e-200 no value: the direction is scaled to unit first."""
    unit = _summary(capfd, "compliance-along=fx")
    scaled = _summary(capfd, f"compliance-along=fx:{weight}")
    assert unit["values"] == scaled["values"] == 6 and 0.004 < unit["min"] < 0.005
    for k in ("min", "max", "mean"):
        assert scaled[k] == pytest.approx(unit[k], rel=1e-12)


@pytest.mark.parametrize("load", [1e160, 1e-200, 1e308])
def test_a_deflection_is_the_load_times_the_unit_deflection(capfd, load):
    """deflection:fx=1e160 said "no value at any pose" though 4.5e157 m is representable."""
    unit = _summary(capfd, "deflection:fx=1")
    scaled = _summary(capfd, f"deflection:fx={load:g}")
    assert scaled["values"] == 6
    for k in ("min", "max", "mean"):
        assert scaled[k] == pytest.approx(load * unit[k], rel=1e-12)
