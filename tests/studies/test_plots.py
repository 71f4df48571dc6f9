"""The figures of a report draw the report's numbers."""
from __future__ import annotations

import pytest

from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import plots
from pm2e_pin.studies import simulation as S
from pm2e_pin.studies import validation as V


@pytest.fixture(scope="module")
def report(mech_III, tmp_path_factory):
    d = tmp_path_factory.mktemp("p")
    eps = S.parse_resolutions(None)
    sim = S.simulate(mech_III, S.parse_poses(mech_III, "III-a,III-c"), S.parse_displacements(
        mech_III, "e1.x=5mm;e2.y=5mm"), "differential", eps, S.parse_noise("resolution", eps), seed=2)
    M.write_measurements(d / "d.csv", mech_III, sim.rows)
    return V.validate(mech_III, M.read_measurements(d / "d.csv", mech_III), ignore=("rz",))


def test_the_box_plot_draws_the_reports_medians_quartiles_and_notches(report, tmp_path):
    drawn = plots.box_stats_of(report, "dof")
    assert [s["label"].split("\n")[0] for s in drawn] == report.models
    for s, m in zip(drawn, report.models):
        st = report.stats(m, "dof")
        assert (s["med"], s["q1"], s["q3"]) == pytest.approx((st.median, st.q1, st.q3), rel=1e-14)
        assert (s["cilo"], s["cihi"]) == pytest.approx(st.notch, rel=1e-14)
    assert plots.box_plot(report, tmp_path / "b.png", "title") == ["dof"]
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"


def test_the_scatter_plot_has_a_panel_per_set(report, tmp_path):
    assert plots.scatter_plot(report, tmp_path / "s.png") == ["force.dof"]
    assert (tmp_path / "s.png").stat().st_size > 10_000
