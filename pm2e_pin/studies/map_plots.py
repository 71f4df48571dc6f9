"""Figures of maps and sweeps (matplotlib, Agg: no display needed), written atomically as PNG.

A map over one coordinate is a line per metric; over two, a heat map with contour lines; over
three, heat maps of slices along the third coordinate. Poses that are not reachable are masked
(grey) and counted in the panel's title, as are poses where a metric has no value (a free
direction of a singular K). Colour bars carry the metric's unit; the figure's title names the
model, the pose chart, the loading variant and the load. A sweep over one parameter is a line of
the metric's worst and mean over the workspace per design; over two, a heat map of the worst
value; the best design is marked.
"""
from __future__ import annotations

import io

import numpy as np

from ..errors import Pm2eError
from ..files import write_atomic

PANEL = (5.2, 4.2)  # inches per panel
DPI = 100
MAX_SLICES = 4  # slices of a 3-D map shown
UNREACHABLE_COLOUR = "#d9d9d9"


def figure_size(rows: int, cols: int) -> tuple[int, int]:
    """The PNG's size in pixels for a figure of rows x cols panels (the tests check it)."""
    return int(round(PANEL[0] * cols * DPI)), int(round(PANEL[1] * rows * DPI + 60))


def _figure(rows: int, cols: int):
    from matplotlib.figure import Figure
    w, h = figure_size(rows, cols)
    return Figure(figsize=(w / DPI, h / DPI), dpi=DPI, layout="constrained")


def _title(fig, text: str, cols: int) -> None:
    """The figure's title, each line wrapped to the figure's width."""
    import textwrap
    width = int(PANEL[0] * cols * DPI / 6.5)  # characters of 9 pt per line
    lines = [w for line in text.splitlines() for w in textwrap.wrap(line, width) or [""]]
    fig.suptitle("\n".join(lines), fontsize=9)


def _save(fig, path: str) -> None:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    write_atomic(path, buf.getvalue(), "plot")


def map_title(m, chart_text: str, model_name: str) -> str:
    structural = "" if m.structural else ", no structural compliance"
    from ..statics.loads import loads_text
    load = loads_text(m.loads or {})
    partial = "  [PARTIAL: interrupted]" if m.partial else ""
    g = m.grid
    fixed = ", ".join(f"{k} = {v:g} {g.chart.unit(k)}" for k, v in g.fixed.items())
    rest = f"other coordinates from pose '{g.base.name}'" if g.base is not None and g.base.name else ""
    held = "; ".join(p for p in (f"fixed {fixed}" if fixed else "", rest) if p)
    return (f"{model_name}: K ({m.loading} loading{structural}, frame {m.frame}); {load}{partial}\n{chart_text}"
            + (f"\n{held}" if held else ""))


def plot_map(m, path: str, metrics: list[str], model_name: str, chart_text: str) -> tuple[int, int]:
    """Write the PNG of a map (module docstring); returns its size in pixels."""
    grid = m.grid
    if grid is None:
        raise Pm2eError(None, "--plot", "a plot needs a grid (a map over a list of poses has no coordinates)")
    dims = len(grid.shape)
    if dims > 3:
        raise Pm2eError(None, "--plot", f"a plot shows 1-, 2- or 3-dimensional grids; this one has {dims} axes "
                        "(write --csv or --out instead)")
    if dims == 3:
        slices = _slices(grid.shape[2])
        rows, cols = len(metrics), len(slices)
    else:
        slices, rows, cols = None, 1, len(metrics)
    fig = _figure(rows, cols)
    axes = fig.subplots(rows, cols, squeeze=False)
    reach = m.reachable.reshape(grid.shape)
    for r, name in enumerate(metrics):
        values = m.metrics[name].reshape(grid.shape)
        label = f"{name} ({m.units[name]})"
        if dims == 1:
            _line(axes[0, r], grid, values, reach, label)
        elif dims == 2:
            _heat(fig, axes[0, r], grid, values, reach, label, None, None)
        else:
            finite = values[np.isfinite(values)]
            lim = (finite.min(), finite.max()) if len(finite) else (0.0, 1.0)
            for c, k in enumerate(slices):
                third = grid.axes[2]
                _heat(fig, axes[r, c], grid, values[:, :, k], reach[:, :, k], label, lim,
                      f"{third.name} = {third.values[k]:.4g} {grid.chart.unit(third.name)}")
    _title(fig, map_title(m, chart_text, model_name), cols)
    _save(fig, path)
    return figure_size(rows, cols)


def _slices(n: int) -> list[int]:
    if n <= MAX_SLICES:
        return list(range(n))
    return sorted({int(round(v)) for v in np.linspace(0, n - 1, MAX_SLICES)})


def _counts(values: np.ndarray, reach: np.ndarray) -> str:
    unreachable = int((~reach).sum())
    no_value = int((reach & ~np.isfinite(values)).sum())
    parts = [f"{unreachable} of {reach.size} unreachable"]
    if no_value:
        parts.append(f"{no_value} without a value (free direction)")
    return ", ".join(parts)


def _axis_label(grid, k: int) -> str:
    a = grid.axes[k]
    return f"{a.name} ({grid.chart.unit(a.name)})"


def _line(ax, grid, values, reach, label):
    x = grid.axes[0].values
    shown = np.where(reach & np.isfinite(values), values, np.nan)
    ax.plot(x, shown, "-o", ms=3, lw=1.2, color="C0")
    bad = ~reach
    if bad.any():
        y0 = np.nanmin(shown) if np.isfinite(shown).any() else 0.0
        ax.plot(x[bad], np.full(bad.sum(), y0), "x", color="C3", label="unreachable")
        ax.legend(fontsize=8)
    ax.set_xlabel(_axis_label(grid, 0))
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.set_title(_counts(values, reach), fontsize=8)


def _norm(shown, lim):
    """A logarithmic colour scale for positive values that span more than two decades (a condition
    number near a singularity), linear otherwise."""
    from matplotlib.colors import LogNorm, Normalize
    lo, hi = lim if lim is not None else ((shown.min(), shown.max()) if shown.count() else (0.0, 1.0))
    if lo > 0 and hi / lo > 100:
        return LogNorm(vmin=lo, vmax=hi)
    return Normalize(vmin=lo, vmax=hi)


def _heat(fig, ax, grid, values, reach, label, lim, subtitle):
    x, y = grid.axes[0].values, grid.axes[1].values
    shown = np.ma.masked_where(~(reach & np.isfinite(values)), values)
    ax.set_facecolor(UNREACHABLE_COLOUR)
    mesh = ax.pcolormesh(x, y, shown.T, shading="nearest", cmap="viridis", norm=_norm(shown, lim))
    if shown.count() > 3 and np.ptp(shown.compressed()) > 0 and min(shown.shape) > 1:
        cs = ax.contour(x, y, shown.T, levels=8, colors="k", linewidths=0.6, alpha=0.8)
        ax.clabel(cs, fontsize=6, fmt="%.3g")
    bar = fig.colorbar(mesh, ax=ax)
    bar.set_label(label)
    ax.set_xlabel(_axis_label(grid, 0))
    ax.set_ylabel(_axis_label(grid, 1))
    title = _counts(values, reach)
    ax.set_title(f"{subtitle}\n{title}" if subtitle else title, fontsize=8)


def plot_sweep(sweep, path: str, model_name: str) -> tuple[int, int]:
    """The PNG of a sweep: the first metric's worst (and mean) value over the workspace per design."""
    params = sweep.parameters
    if len(params) > 2:
        raise Pm2eError(None, "--plot", f"a sweep plot shows one or two --vary parameters; this sweep has "
                        f"{len(params)} (write --csv instead)")
    name = sweep.metric_names[0]
    unit = sweep.units[name]
    fig = _figure(1, 1)
    ax = fig.subplots()
    worst = sweep.worst[name]
    best = sweep.best
    if len(params) == 1:
        p = params[0]
        x = sweep.values[p.name]
        ax.plot(x, worst, "-o", ms=4, label="worst over the workspace")
        ax.plot(x, sweep.mean[name], "--s", ms=3, label="mean over the workspace")
        if best is not None:
            ax.plot([x[best]], [worst[best]], "*", ms=14, color="C3", label="best design")
        ax.set_xlabel(f"{p.name} ({p.unit})")
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    else:
        a, b = params
        xa, xb = sweep.axis_values[a.name], sweep.axis_values[b.name]
        W = worst.reshape(len(xa), len(xb))
        shown = np.ma.masked_invalid(W)
        ax.set_facecolor(UNREACHABLE_COLOUR)
        mesh = ax.pcolormesh(xa, xb, shown.T, shading="nearest", cmap="viridis")
        if shown.count() > 3 and np.ptp(shown.compressed()) > 0:
            cs = ax.contour(xa, xb, shown.T, levels=8, colors="k", linewidths=0.6)
            ax.clabel(cs, fontsize=6, fmt="%.3g")
        fig.colorbar(mesh, ax=ax).set_label(f"worst {name} ({unit})")
        if best is not None:
            ia, ib = np.unravel_index(best, (len(xa), len(xb)))
            ax.plot([xa[ia]], [xb[ib]], "*", ms=14, color="C3")
        ax.set_xlabel(f"{a.name} ({a.unit})")
        ax.set_ylabel(f"{b.name} ({b.unit})")
    _title(fig, f"{model_name}: design sweep, the worst {name} over the workspace {sweep.grid_text}\n"
                   f"{sweep.loading} loading; {sweep.chart_text}" + ("  [PARTIAL: interrupted]" if sweep.partial
                                                                        else ""), 1)
    _save(fig, path)
    return figure_size(1, 1)
