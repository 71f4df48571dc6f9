"""The figures of a report draw the report's numbers."""
from __future__ import annotations

import numpy as np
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
    fig, pools = plots.box_figure(report, "title")
    assert pools == ["dof"] and len(fig.axes) == 1
    ax = fig.axes[0]
    assert ax.get_ylabel() == "normalised error (pred - meas) / meas  (Eqs. 3.26, 6.33)"
    assert [t.get_text() for t in ax.get_xticklabels()] == [s["label"] for s in drawn]
    boxes = [p for p in ax.patches if type(p).__name__ == "PathPatch"]
    assert len(boxes) == len(report.models)
    for box, m in zip(boxes, report.models):  # a notched box's outline: q1, the notch, the median, q3
        st = report.stats(m, "dof")
        ys = np.unique(box.get_path().vertices[:, 1])
        np.testing.assert_allclose(ys, sorted([st.q1, *st.notch, st.median, st.q3]), rtol=1e-12)
    assert plots.box_plot(report, tmp_path / "b.png", "title") == ["dof"]
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"


def test_the_scatter_plot_draws_each_models_predicted_against_measured_changes_and_trend(report, tmp_path):
    fig, names = plots.scatter_figure(report)
    assert names == ["force.dof"] and len(fig.axes) == 1
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("measured change [N]", "predicted change [N]")
    els = report.trend_sets()["force.dof"]
    r2 = report.r2()
    points = {c.get_label().split(":")[0]: c.get_offsets() for c in ax.collections if c.get_offsets().size}
    assert sorted(points) == sorted(report.models)
    lines = {line.get_label(): line for line in ax.get_lines()}
    meas = np.array([e.measured for e in els])
    for m in report.models:
        want = np.array([(e.measured, e.predicted[m]) for e in els if e.predicted.get(m) is not None])
        assert len(want) == len(els)  # every recorded component of the set is drawn for every model
        np.testing.assert_allclose(np.asarray(points[m]), want, rtol=1e-14)
        t = r2[m]["force.dof"]
        (trend,) = [line for line in ax.get_lines() if line.get_color() == plots.COLOURS[m]]
        np.testing.assert_allclose(trend.get_xdata(), [meas.min(), meas.max()], rtol=1e-14)
        np.testing.assert_allclose(trend.get_ydata(), t["slope"] * np.array([meas.min(), meas.max()]) + t["intercept"],
                                   rtol=1e-12)
        assert any(c.get_label() == f"{m}: R$^2$ = {t['r2']:.3f}, slope {t['slope']:.2f}" for c in ax.collections)
    x, y = lines["predicted = measured"].get_data()
    assert list(x) == list(y)
    band = [p for p in ax.patches if p.get_label().startswith("below the threshold")]
    assert len(band) == 1
    thres = max(e.threshold for e in els)
    np.testing.assert_allclose([band[0].get_x(), band[0].get_x() + band[0].get_width()], [-thres, thres], rtol=1e-14)
    assert plots.scatter_plot(report, tmp_path / "s.png") == ["force.dof"]
    assert (tmp_path / "s.png").read_bytes()[:4] == b"\x89PNG"
