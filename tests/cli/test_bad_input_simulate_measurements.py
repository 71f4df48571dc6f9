"""``pm2e simulate-measurements``: noise and resolutions that leave the floats, seeds, and options
that name themselves (``--truth``, ``--zero-pose``): one line, exit 2, nothing written."""
from __future__ import annotations

import pytest
from conftest import MODELS
from support import Case, assert_one_line, pm2e

from pm2e_pin.studies import measurements

MECH_III = MODELS / "mechanism_III.urdf"
MECH_IV = MODELS / "mechanism_IV.urdf"


def _simulate(*options, truth=("--truth", "thesis"), model=MECH_III, poses="III-a"):
    return lambda t: ["simulate-measurements", model, "--poses", poses, *truth, *options, "-o", t / "out.csv"]


def _static(*options):
    return lambda t: ["simulate-measurements", MECH_IV, "--static", *options, "-o", t / "out.csv"]


CASES = [
    # ------------------------------------------------------------------ noise and resolutions beyond the floats
    Case("noise", "f=1e308N", _simulate("--noise", "f=1e308N"), 2,
         r"^pm2e: error: --noise: 'f=1e308N': readings 8 standard deviations out would overflow a float: at most "
         r"2\.25e\+307 N$"),
    Case("noise", "a unit that overflows", _simulate("--noise", "f=1e306kN"), 2,
         r"^pm2e: error: --noise: '1e306kN' overflows a float \(beyond 1\.8e\+308 N\)$"),
    Case("noise", "subnormal", _simulate("--noise", "f=1e-320N"), 2,
         r"^pm2e: error: --noise: '1e-320N' is below the smallest normal float \(2\.23e-308 N\): not representable$"),
    Case("noise", "underflows to 0", _simulate("--noise", "m=1e-330Nm"), 2,
         r"^pm2e: error: --noise: '1e-330Nm' is below the smallest normal float \(2\.23e-308 N m\)"),
    Case("noise", "positioning noise that overflows the readings", _simulate("--noise", "dp=1e300m"), 2,
         r"^pm2e: error: --noise: a simulated reading overflows a float \(beyond 1\.8e\+308\): "
         r"m=0Nm,f=0N,dphi=0rad,dp=1e\+300m is too large$"),
    Case("noise", "positioning noise that overflows the displacement", _simulate("--noise", "dp=1e307m"), 2,
         r"^pm2e: error: --noise: the displacement's size with its noise overflows a float"),
    Case("resolutions", "eps_f=1e-320N", _simulate("--resolutions", "eps_f=1e-320N"), 2,
         r"^pm2e: error: --resolutions: '1e-320N' is below the smallest normal float \(2\.23e-308 N\): not "
         r"representable$"),
    Case("resolutions", "eps_dp underflows to 0", _simulate("--resolutions", "eps_dp=1e-400m"), 2,
         r"^pm2e: error: --resolutions: '1e-400m' is below the smallest normal float"),
    Case("resolutions", "eps_m=1e309Nm", _simulate("--resolutions", "eps_m=1e309Nm"), 2,
         r"^pm2e: error: --resolutions: '1e309Nm' overflows a float"),
    Case("resolutions", "as noise, too large", _simulate("--noise", "resolution", "--resolutions", "eps_f=1.7e308N"), 2,
         r"^pm2e: error: --noise: a simulated reading overflows a float"),
    # ------------------------------------------------------------------ options
    Case("options", "--seed -1", _simulate("--seed", "-1"), 2,
         r"^pm2e: error: --seed: -1: a seed is a whole number >= 0$"),
    Case("options", "--truth bogus", _simulate(truth=("--truth", "bogus")), 2,
         r"^pm2e: error: --truth: unknown model 'bogus' \(models: none, thesis, exact, differential, none-rigid, "
         r"thesis-rigid, exact-rigid\)$"),
    Case("options", "--truth of two models", _simulate(truth=("--truth", "thesis,exact")), 2,
         r"^pm2e: error: --truth: give one true model, not 2$"),
    Case("options", "no --truth", _simulate(truth=()), 2, r"^pm2e: error: --truth: give the true model: none, thesis"),
    Case("options", "--zero-pose nosuch", _static("--zero-pose", "nosuch"), 2,
         r"^pm2e: error: --zero-pose: unknown pose name \(known: a0, a1,"),
    Case("options", "--zero-pose of two poses", _static("--zero-pose", "a0,a1"), 2,
         r"^pm2e: error: --zero-pose: give one pose, not 2$"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_bad_input_gives_one_line(case, tmp_path, capfd):
    assert_one_line(case, tmp_path, capfd)
    assert not (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("eps_f", [1e-15, 1e-300, 1e300])
def test_a_small_or_large_resolution_is_written_as_given_and_read_back(tmp_path, capfd, eps_f, mech_III):
    """eps_f=1e-320N was written as 0.0 (rounded to 12 decimals): now refused; one of 1e-15 N is kept,
    and every reading is a finite multiple of it (none written as "not recorded")."""
    out = tmp_path / "out.csv"
    code, _, err = pm2e(capfd, "simulate-measurements", MECH_III, "--poses", "III-a", "--truth", "thesis",
                        "--resolutions", f"eps_f={eps_f!r}N", "-o", out)
    assert code == 0 and err == [], err
    data = measurements.read_measurements(out, mech_III)
    assert all(r.eps["eps_f"] == pytest.approx(eps_f, rel=1e-11) for r in data.records)
    assert all(r.recorded.all() for r in data.records)
