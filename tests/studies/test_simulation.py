"""Synthetic measurements: the thesis's protocols, quantisation, seeded noise, what cannot be simulated."""
from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import model_path
from support import run

import pm2e_pin
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import published as P
from pm2e_pin.studies import simulation as S


@pytest.mark.parametrize("name, records", [("mechanism_I", 8 * 3), ("mechanism_II", 6 * 4),
                                           ("mechanism_III", 5 * 4 * 2), ("mechanism_IV", 6 * 9 * 2)])
def test_the_default_protocol_is_the_thesis_measurement_plan(tmp_path, name, records):
    """Sects. 3.2.4, 6.3.1: Mechanism III at Table 6.1's five poses with four 5 mm displacements,
    both sensors; Mechanism IV at Table 6.2's six poses with nine displacements."""
    out = tmp_path / f"{name}.csv"
    run("simulate-measurements", model_path(f"{name}.urdf"), "--truth", "exact", "-o", out)
    mech = pm2e_pin.load_mechanism(model_path(f"{name}.urdf"))
    data = M.read_measurements(out, mech)
    assert len(data.records) == records
    assert [r.pose.name for r in data.records][::records // len(P.MEASUREMENT_PLANS[name]["poses"])] == \
        list(P.MEASUREMENT_PLANS[name]["poses"])
    assert data.comments[0] == "SYNTHETIC DATA - not measured on a prototype."
    assert all(r.source.startswith("synthetic:") for r in data.records)


def test_without_noise_the_readings_are_quantised_to_the_resolution(mech_III, tmp_path):
    out = tmp_path / "q.csv"
    run("simulate-measurements", model_path("mechanism_III.urdf"), "--truth", "thesis", "-o", out,
        "--resolutions", "eps_dphi=0.0125rad,eps_dp=0.5mm,eps_m=1mNm,eps_f=20mN")
    for r in M.read_measurements(out, mech_III).records:
        assert r.eps == pytest.approx({"eps_dphi": 0.0125, "eps_dp": 5e-4, "eps_m": 1e-3, "eps_f": 0.02})
        for w in (r.before, r.after):
            assert np.allclose(w[1:] / 0.02, np.round(w[1:] / 0.02), atol=1e-9)
            assert np.allclose(w[:1] / 1e-3, np.round(w[:1] / 1e-3), atol=1e-9)


def test_noise_is_seeded(tmp_path):
    args = [model_path("mechanism_I.urdf"), "--truth", "exact", "--poses", "I-a,I-b", "--noise", "resolution"]
    run("simulate-measurements", *args, "--seed", "3", "-o", tmp_path / "a.csv")
    run("simulate-measurements", *args, "--seed", "3", "-o", tmp_path / "b.csv")
    run("simulate-measurements", *args, "--seed", "4", "-o", tmp_path / "c.csv")
    run("simulate-measurements", *args[:-2], "-o", tmp_path / "d.csv")
    a, b, c, d = ((tmp_path / f"{x}.csv").read_text() for x in "abcd")
    assert a == b and a != c and a != d
    assert "seed 3" in a and "no noise" in d


def test_rotation_about_the_midpoint_of_the_end_effectors(mech_IV):
    """Fig. 6.4: both jaws turned by 1/8 rad about the vertical axis between them: each reference
    point moves along the arc, the chord added to its translation."""
    cfg = pm2e_pin.assemble(mech_IV, "IV-b")
    d = S.parse_displacement(mech_IV, "e1.rz=0.125rad,e2.rz=0.125rad,about=midpoint")
    t = S.displacement_twist(mech_IV, cfg, d)
    p1, p2 = cfg.reference_point("ee1"), cfg.reference_point("ee2")
    c = (p1 + p2) / 2
    a = 0.125
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    for k, p in enumerate((p1, p2)):
        assert np.allclose(t[6 * k:6 * k + 3], [0, 0, 0.125])
        assert np.allclose(t[6 * k + 3:6 * k + 5], R @ (p - c)[:2] - (p - c)[:2], atol=1e-15)
        assert t[6 * k + 5] == 0.0


def test_records_the_truth_cannot_give_are_reported(tmp_path):
    out = run("simulate-measurements", model_path("mechanism_IV.urdf"), "--truth", "differential", "--poses",
              "IV-a", "-o", tmp_path / "iv.csv")
    skipped = [line for line in out.stdout.splitlines() if line.startswith("not simulated:")]
    assert len(skipped) == 7 * 2 and all("cannot be re-assembled" in s for s in skipped)
    assert "wrote 4 synthetic records" in out.stdout
    text = (tmp_path / "iv.csv").read_text()
    assert text.count("# not simulated: IV-a/d") == 14


def test_static_data_of_table_5_1(mech_IV, tmp_path):
    run("simulate-measurements", model_path("mechanism_IV.urdf"), "--static", "-o", tmp_path / "s.csv")
    data = M.read_measurements(tmp_path / "s.csv", mech_IV, static=True)
    assert len(data.records) == 18 * 2 and all(r.zero_pose.name == "a0" for r in data.records)
    a0 = [r for r in data.records if r.pose.name == "a0"]
    assert all(np.all(r.wrench == 0) for r in a0)  # zeroed there


@pytest.mark.parametrize("args, message", [
    (["--truth", "exact", "--displacements", "x=5"], "'5' has no unit"),
    (["--truth", "exact", "--displacements", "q=5mm"], "unknown axis 'q'"),
    (["--truth", "exact", "--displacements", "x=5N"], "'N' is not a length unit"),
    (["--truth", "exact", "--displacements", "rz=1rad,about=midpoint"], "about=midpoint"),
    (["--truth", "exactly"], "unknown model 'exactly'"),
    (["--truth", "exact", "--noise", "f=-1N"], "'f' must not be negative"),
    (["--truth", "exact", "--resolutions", "eps_f=0N"], "'eps_f' must be positive"),
    (["--truth", "exact", "--poses", "I-q"], "unknown pose name"),
    (["--truth", "exact", "--poses", "x=0.6,y=0.1,rz=0"],
     "--poses: pose 'x=0.6,y=0.1,rz=0': unreachable: loop 'leg1' cannot close"),
    (["--truth", "exact", "--sensor", "h_s=1mm"], "give h_s=LENGTH,theta=ANGLE"),
])
def test_bad_options_are_one_line_with_exit_2(tmp_path, args, message):
    out = run("simulate-measurements", model_path("mechanism_I.urdf"), *args, "-o", tmp_path / "x.csv", check=False)
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
    assert not (tmp_path / "x.csv").exists()


def test_a_model_without_a_plan_needs_poses_and_displacements(tmp_path):
    out = run("simulate-measurements", model_path("griffis_duffy_3rpr.urdf"), "--truth", "exact", "-o",
              tmp_path / "g.csv", check=False)
    assert out.returncode == 2 and "no measurement plan of the thesis" in out.stderr
    run("simulate-measurements", model_path("griffis_duffy_3rpr.urdf"), "--truth", "exact", "--poses", "GD",
        "--displacements", "x=1mm;rz=10mrad", "--sensor", "h_s=0mm,theta=0deg", "-o", tmp_path / "g.csv")
    assert (tmp_path / "g.csv").read_text().count("\nGD/d") == 2
