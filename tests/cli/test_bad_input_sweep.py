"""``pm2e sweep``: too many designs, a workspace grid too large, and errors of ``--over`` that name
``--over`` (not ``--grid``): one line, exit 2, before anything large is allocated."""
from __future__ import annotations

import pytest
from conftest import MODELS
from support import Case, assert_one_line

MECH_I = MODELS / "mechanism_I.urdf"
MECH_IV = MODELS / "mechanism_IV.urdf"
OVER = "x=0.17:0.19:3,y=0.14:0.15:2"
LIMIT = r"the limit is [\d.,]+ [KMGTPE]iB \(an eighth of the physical memory, docs/maps.md\)"


def _sweep(*vary, over=OVER, metric="kmin-trans", fixed="rz=0", model=MECH_I):
    flags = [a for v in vary for a in ("--vary", v)]
    return lambda t: ["sweep", model, *flags, "--over", over, "--fixed", fixed, "--metric", metric]


CASES = [
    Case("--vary", "a parameter varied twice", _sweep("leg1_p.stiffness=100:400:2", "leg*_p.stiffness=100:400:2"), 2,
         r"^pm2e: error: --vary: parameter 'leg1_p.stiffness' is varied twice$"),
    Case("size", "10^9 designs", _sweep("leg*_p.stiffness=100:400:1000000000"), 2,
         r"^pm2e: error: --vary: 1,000,000,000 designs would take 1\.86 TiB at 2048 bytes a design; " + LIMIT +
         r": at most [\d,]+ designs$"),
    Case("size", "10^10 designs of two parameters", _sweep("leg1_p.stiffness=100:400:100000",
                                                           "leg2_p.stiffness=100:400:100000"), 2,
         r"--vary: 10,000,000,000 designs would take 18\.6 TiB at 2048 bytes a design; " + LIMIT),
    Case("size", "a design N of 40 digits", _sweep("leg1_p.stiffness=100:400:" + "9" * 40), 2,
         r"--vary: leg1_p.stiffness: '100:400:99999999999999999999999999999\.\.\.': N has 40 digits"),
    Case("size", "--over of 10^10 poses",
         _sweep("leg*_p.stiffness=100:400:2", over="x=0.1:0.2:100000,y=0.1:0.2:100000"), 2,
         r"^pm2e: error: --over: 10,000,000,000 poses would take 2\.42 TiB at 266 bytes a pose; " + LIMIT),
    Case("--over", "one point", _sweep("leg*_p.stiffness=100:400:2", over="x=0.1:0.2:1"), 2,
         r"^pm2e: error: --over: x: '0.1:0.2:1': N = 1 points: a grid axis needs at least 2"),
    Case("--over", "unknown coordinate", _sweep("leg*_p.stiffness=100:400:2", over="q=0:1:3"), 2,
         r"^pm2e: error: --over: unknown coordinate 'q' \(the pose chart's: x, y, rz\)$"),
    Case("--over", "a pair and an own coordinate", _sweep("leg1_r2.rest=4.7:4.72:2", over="dx=0.1:0.12:2",
                                                          fixed="e1.x=-0.05", metric="e1.kmin-trans", model=MECH_IV),
         2, r"^pm2e: error: --over/--fixed: 'dx' and 'e1.x' both set the end-effectors' x"),
    Case("--over", "a range that overflows", _sweep("leg*_p.stiffness=100:400:2", over="x=-1e308:1e308:3"), 2,
         r"^pm2e: error: --over: x: '-1e308:1e308:3': STOP - START overflows a float"),
    Case("metrics", "a deflection that overflows is the option's error, not every design's",
         _sweep("leg*_p.stiffness=100:400:2", metric="deflection-rot:mz=1e308"), 2,
         r"^pm2e: error: --metric: 'deflection-rot:mz=1e308': the deflection overflows a float"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)
