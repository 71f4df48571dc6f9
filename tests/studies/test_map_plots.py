"""studies/map_plots.py: a map's figure draws the map's metric reshaped to its grid (a line over one
coordinate, heat maps and contours over two, slices over three), unreachable poses masked and counted,
axes and colour bars labelled with units; a sweep's figure draws each design's worst and mean value."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import MODELS
from matplotlib.contour import ContourSet
from PIL import Image

import pm2e_pin as pm
from pm2e_pin.formats import load_design
from pm2e_pin.studies import map_plots as MP
from pm2e_pin.studies.grids import make_grid
from pm2e_pin.studies.maps import stiffness_map
from pm2e_pin.studies.sweeps import design_sweep

METRICS = ["kmin-trans", "cond-trans"]
UNITS = {"kmin-trans": "N/m", "cond-trans": "1"}


@pytest.fixture(scope="module")
def mech():
    return pm.load_mechanism(MODELS / "mechanism_I.urdf")


def _map(mech, over, fixed=None):
    m = stiffness_map(mech, make_grid(mech, over, fixed), metrics=METRICS, progress=False)
    assert m.units == UNITS
    return m


def _panels(fig):
    """The panels (not the colour bars): the axes with an x label."""
    return [ax for ax in fig.axes if ax.get_xlabel()]


def _mesh(ax):
    (mesh,) = [c for c in ax.collections if type(c).__name__ == "QuadMesh"]
    return mesh


def test_a_map_over_one_coordinate_is_a_line_per_metric_unreachable_masked(mech, drawn, tmp_path):
    m = _map(mech, "x=0.0:0.4:9", "y=0.15,rz=0")
    reach = m.reachable
    assert reach.sum() == 5  # the premise: the ends of the line are out of reach
    size = MP.plot_map(m, str(tmp_path / "m.png"), METRICS, "mechanism_I", "a chart")
    assert size == MP.figure_size(1, 2) == Image.open(tmp_path / "m.png").size
    panels = _panels(drawn[0])
    assert len(panels) == 2
    x = m.grid.axes[0].values
    for ax, name in zip(panels, METRICS):
        line, marks = ax.get_lines()
        np.testing.assert_allclose(line.get_xdata(), x, rtol=1e-15)
        np.testing.assert_allclose(line.get_ydata(), np.where(reach, m.metrics[name], np.nan), rtol=1e-15)
        np.testing.assert_allclose(marks.get_xdata(), x[~reach], rtol=1e-15)
        assert marks.get_label() == "unreachable"
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", f"{name} ({UNITS[name]})")
        assert ax.get_title() == "4 of 9 unreachable"


def test_a_map_over_two_coordinates_is_its_metric_on_the_grid(mech, drawn, tmp_path):
    m = _map(mech, "x=0.1:0.3:5,y=0.05:0.3:4", "rz=0")
    reach = m.reachable.reshape(5, 4)
    assert (~reach).sum() == 2
    MP.plot_map(m, str(tmp_path / "m.png"), METRICS, "mechanism_I", "a chart")
    fig = drawn[0]
    panels = _panels(fig)
    bars = [ax for ax in fig.axes if ax not in panels]
    for ax, bar, name in zip(panels, bars, METRICS):
        values = m.metrics[name].reshape(5, 4)
        mesh = _mesh(ax)
        shown = mesh.get_array().reshape(4, 5)
        np.testing.assert_array_equal(np.ma.getmaskarray(shown), ~reach.T)
        np.testing.assert_allclose(shown.compressed(), values.T[reach.T], rtol=1e-15)
        np.testing.assert_allclose((mesh.norm.vmin, mesh.norm.vmax), (values[reach].min(), values[reach].max()),
                                   rtol=1e-15)
        (cs,) = [c for c in ax.collections if isinstance(c, ContourSet)] or [
            c for c in ax.get_children() if isinstance(c, ContourSet)]
        levels = np.asarray(cs.levels)
        assert len(levels) >= 3 and np.all(np.diff(levels) > 0)
        lo, hi = values[reach].min(), values[reach].max()  # the levels span the values, a level past each end
        assert levels[0] <= lo < levels[1] and levels[-2] < hi <= levels[-1]
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("x (m)", "y (m)")
        assert bar.get_ylabel() == f"{name} ({UNITS[name]})"
        assert ax.get_title() == "2 of 20 unreachable"
    title = fig.get_suptitle()
    assert title.startswith("mechanism_I: K (") and "a chart" in title and "fixed rz = 0 rad" in title


def test_a_map_over_three_coordinates_is_slices_on_one_colour_scale(mech, drawn, tmp_path):
    m = _map(mech, "x=0.15:0.21:3,y=0.12:0.17:2,rz=-0.2:0.2:5")
    size = MP.plot_map(m, str(tmp_path / "m.png"), METRICS, "mechanism_I", "a chart")
    slices = [0, 1, 3, 4]  # MAX_SLICES of 5, evenly spread
    assert size == MP.figure_size(2, len(slices)) == Image.open(tmp_path / "m.png").size
    panels = _panels(drawn[0])
    assert len(panels) == 2 * len(slices)
    rz = m.grid.axes[2].values
    for r, name in enumerate(METRICS):
        values = m.metrics[name].reshape(3, 2, 5)
        for c, k in enumerate(slices):
            ax = panels[r * len(slices) + c]
            mesh = _mesh(ax)
            np.testing.assert_allclose(np.asarray(mesh.get_array()).reshape(2, 3), values[:, :, k].T, rtol=1e-15)
            np.testing.assert_allclose((mesh.norm.vmin, mesh.norm.vmax), (values.min(), values.max()), rtol=1e-15)
            assert ax.get_title().split("\n")[0] == f"rz = {rz[k]:.4g} rad"


def test_a_map_without_a_grid_is_refused_by_name(mech, tmp_path):
    m = dataclasses.replace(_map(mech, "x=0.15:0.21:2", "y=0.15,rz=0"), grid=None)
    with pytest.raises(pm.Pm2eError, match="--plot: a plot needs a grid"):
        MP.plot_map(m, str(tmp_path / "m.png"), METRICS, "mechanism_I", "a chart")
    assert not (tmp_path / "m.png").exists()


def test_a_sweep_over_one_parameter_draws_each_designs_worst_and_mean(drawn, tmp_path):
    s = design_sweep(load_design(MODELS / "mechanism_I.urdf"), ["leg2_p.stiffness=60:200:4"],
                     "x=0.15:0.21:3,y=0.12:0.17:2", ["kmin-trans"], fixed="rz=0", progress=False)
    assert MP.plot_sweep(s, str(tmp_path / "s.png"), "mechanism_I") == Image.open(tmp_path / "s.png").size
    (ax,) = drawn[0].axes
    worst, mean, best = ax.get_lines()
    k = s.values["leg2_p.stiffness"]
    np.testing.assert_allclose(worst.get_xdata(), k, rtol=1e-15)
    np.testing.assert_allclose(worst.get_ydata(), s.worst["kmin-trans"], rtol=1e-15)
    np.testing.assert_allclose(mean.get_ydata(), s.mean["kmin-trans"], rtol=1e-15)
    assert np.all(s.mean["kmin-trans"] > s.worst["kmin-trans"])  # the mean of a stiffness over its least
    np.testing.assert_allclose(best.get_xdata(), [k[s.best]], rtol=1e-15)
    assert s.best == int(np.argmax(s.worst["kmin-trans"]))
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("leg2_p.stiffness (N/m)", "kmin-trans (N/m)")


def test_a_sweep_over_two_parameters_is_the_worst_value_on_their_grid(drawn, tmp_path):
    s = design_sweep(load_design(MODELS / "mechanism_I.urdf"), ["leg1_p.stiffness=60:200:3",
                                                                "leg2_p.stiffness=60:200:2"],
                     "x=0.15:0.21:2,y=0.12:0.17:2", ["kmin-trans"], fixed="rz=0", progress=False)
    MP.plot_sweep(s, str(tmp_path / "s.png"), "mechanism_I")
    fig = drawn[0]
    (ax,) = _panels(fig)
    W = np.asarray(s.worst["kmin-trans"]).reshape(3, 2)
    np.testing.assert_allclose(np.asarray(_mesh(ax).get_array()).reshape(2, 3), W.T, rtol=1e-15)
    (star,) = ax.get_lines()
    ia, ib = np.unravel_index(s.best, (3, 2))
    np.testing.assert_allclose((star.get_xdata()[0], star.get_ydata()[0]),
                               (s.axis_values["leg1_p.stiffness"][ia], s.axis_values["leg2_p.stiffness"][ib]),
                               rtol=1e-15)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("leg1_p.stiffness (N/m)", "leg2_p.stiffness (N/m)")
    assert [a.get_ylabel() for a in fig.axes if a is not ax] == ["worst kmin-trans (N/m)"]
