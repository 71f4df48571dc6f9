"""Figures of a validation report, with matplotlib (Agg, no display; imported when first used).

- :func:`box_plot`: notched box plots of the normalised errors per model, one panel per pool
  (Figs. 3.8, 3.9, 6.6, 6.8): the box from q1 to q3, the median, the notch its confidence
  interval (median +- 1.57 IQR / sqrt(n)), whiskers to the last point within 1.5 IQR;
- :func:`scatter_plot`: predicted against measured wrench changes per model with their linear
  trend and R^2, the line pred = meas, and a grey band where measurements are below the
  threshold (Figs. 5.7-5.9, 6.5, 6.7).
"""
from __future__ import annotations

import numpy as np

from .validation import POOLS, Report

COLOURS = {"none": "#7f7f7f", "thesis": "#1f77b4", "exact": "#d62728", "differential": "#2ca02c",
           "none-rigid": "#bcbcbc", "thesis-rigid": "#9ecae1", "exact-rigid": "#ff9896", "static": "#1f77b4"}
POOL_TITLES = {"dof": "along the degrees of freedom", "constrained": "along the constrained directions"}


def _figure(panels: int, width: float = 5.0, height: float = 4.2):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(width * panels, height), dpi=100, layout="constrained")
    return fig, [fig.add_subplot(1, panels, k + 1) for k in range(panels)]


def _save(fig, path) -> None:
    fig.savefig(path, format="png", metadata={"Software": None})


def box_stats_of(report: Report, pool: str) -> list[dict]:
    """matplotlib's box-plot statistics of each model's errors in ``pool`` (what is drawn)."""
    from matplotlib import cbook
    out = []
    for m in report.models:
        errors = report.errors(m, pool)
        if errors:
            (s,) = cbook.boxplot_stats(np.asarray(errors), whis=1.5, labels=[f"{m}\nn={len(errors)}"])
            out.append(s)
    return out


def box_plot(report: Report, path, title: str = "") -> list[str]:
    """Notched box plots (one panel per pool that has errors) written to ``path``; returns the pools drawn."""
    fig, pools = box_figure(report, title)
    if fig is not None:
        _save(fig, path)
    return pools


def box_figure(report: Report, title: str = ""):
    """The figure of :func:`box_plot` (None where no pool has errors) and the pools it draws."""
    pools = [p for p in POOLS if any(report.errors(m, p) for m in report.models)]
    if not pools:
        return None, []
    fig, axes = _figure(len(pools), width=max(4.0, 1.1 * len(report.models) + 1.5))
    for ax, pool in zip(axes, pools):
        stats = box_stats_of(report, pool)
        names = [s["label"].split("\n")[0] for s in stats]
        art = ax.bxp(stats, shownotches=True, showfliers=True, patch_artist=True, widths=0.5)
        for patch, name in zip(art["boxes"], names):
            patch.set_facecolor(COLOURS.get(name, "#cccccc"))
            patch.set_alpha(0.6)
        for med in art["medians"]:
            med.set_color("black")
        ax.axhline(0.0, color="black", lw=0.8, ls=":")
        ax.set_ylabel("normalised error (pred - meas) / meas  (Eqs. 3.26, 6.33)")
        ax.set_title(POOL_TITLES[pool], fontsize=10)
        ax.grid(axis="y", alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig, pools


def scatter_plot(report: Report, path, title: str = "") -> list[str]:
    """Predicted against measured changes, one panel per set (force/moment x pool), written to
    ``path``; returns the sets."""
    fig, names = scatter_figure(report, title)
    if fig is not None:
        _save(fig, path)
    return names


def scatter_figure(report: Report, title: str = ""):
    """The figure of :func:`scatter_plot` (None where no set has a recorded component) and its sets."""
    sets = report.trend_sets()
    names = [s for s in (f"{k}.{p}" for k in ("force", "moment") for p in POOLS) if s in sets]
    if not names:
        return None, []
    r2 = report.r2()
    fig, axes = _figure(len(names), width=4.6)
    for ax, name in zip(axes, names):
        kind, pool = name.split(".")
        unit = "N" if kind == "force" else "N m"
        els = sets[name]
        meas = np.array([e.measured for e in els])
        lo, hi = float(meas.min()), float(meas.max())
        thres = max(e.threshold for e in els)
        ax.axvspan(-thres, thres, color="0.85", zorder=0, label=f"below the threshold ({thres:.3g} {unit})")
        for m in report.models:
            pts = [(e.measured, e.predicted[m]) for e in els if e.predicted.get(m) is not None]
            if not pts:
                continue
            x, y = map(np.asarray, zip(*pts))
            t = r2[m][name]
            label = m if t["r2"] is None else f"{m}: R$^2$ = {t['r2']:.3f}, slope {t['slope']:.2f}"
            ax.scatter(x, y, s=14, color=COLOURS.get(m, "k"), alpha=0.75, label=label)
            if t["r2"] is not None:
                xs = np.array([lo, hi])
                ax.plot(xs, t["slope"] * xs + t["intercept"], color=COLOURS.get(m, "k"), lw=1)
        span = [min(lo, ax.get_ylim()[0]), max(hi, ax.get_ylim()[1])]
        ax.plot(span, span, color="black", lw=0.8, ls="--", label="predicted = measured")
        ax.set_xlabel(f"measured change [{unit}]")
        ax.set_ylabel(f"predicted change [{unit}]")
        ax.set_title(f"{kind}s {POOL_TITLES[pool]}", fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig, names
