"""A validation report as text, markdown, strict JSON and figures (``pm2e validate --report DIR``)."""
from __future__ import annotations

import io
import json
import os

from ..files import atomic_directory
from .validation import POOLS, Report

POOL_WORDS = {"dof": "along the degrees of freedom", "constrained": "along the constrained directions"}
FRAME_WORDS = {"measurement": "the sensor frames before the displacement (Eqs. 6.26, 6.30)",
               "ee": "the reference points with world axes before the displacement (frame E, Eq. 3.22)"}


def _pct(v) -> str:
    return "n/a" if v is None else f"{100 * v:+.1f} %"


def _num(v, fmt=".4g") -> str:
    return "n/a" if v is None else format(v, fmt)


def _stiffness(v) -> str:
    """A minimum diagonal entry; one that is zero but for round-off says so."""
    if v is not None and abs(v) < 1e-10:
        return f"0 (round-off: {v:.2g})" if v else "0"
    return _num(v)


def _p(v) -> str:
    return "n/a" if v is None else f"{v:.2g}"


def summary_lines(report: Report, markdown: bool = False) -> list[str]:
    j = report.as_json()
    f = j["filter"]
    out = []
    what = "static interaction wrenches (Sect. 5.7)" if report.static else "wrench changes"
    out.append(f"{report.model}: {report.records} records of {what} from {report.data}")
    if not report.static:
        out.append("records " + ", ".join(f"{POOL_WORDS[p]}: {n}" for p, n in report.pools.items()))
        out.append(f"comparison frame: {report.frame}, {FRAME_WORDS[report.frame]}")
    out.append(f"thresholds (Eqs. 3.24-3.25, 6.31-6.32; {f['stiffness']} K): k_phi,min = {_stiffness(f['k_phi_min'])} "
               f"N m/rad ({f['k_phi_min_at']}), k_p,min = {_stiffness(f['k_p_min'])} N/m ({f['k_p_min_at']})")
    for t in f["thresholds"]:
        out.append(f"  dm_thres = {t['moment']:.4g} N m, df_thres = {t['force']:.4g} N for {t['records']} records "
                   f"(eps_dphi {t['eps_dphi']:g} rad, eps_dp {t['eps_dp']:g} m, eps_m {t['eps_m']:g} N m, "
                   f"eps_f {t['eps_f']:g} N)")
    out.append(f"filter: {f['elements']} components: {f['kept']} kept, {f['removed']} removed (below the threshold), "
               f"{f['not_recorded']} not recorded, {f['ignored']} ignored" +
               (f" ({', '.join(f['ignored_axes'])})" if f["ignored_axes"] else ""))
    for m, items in sorted(report.unavailable.items()):
        out.append(f"{m}: no prediction for {len(items)} records (e.g. line {items[0]['line']}: "
                   f"{items[0]['reason']})")
    return out


def stats_table(report: Report, pool: str, markdown: bool) -> list[str]:
    rows = []
    for m in report.models:
        s = report.stats(m, pool)
        notch = "n/a" if s.notch is None else f"{_pct(s.notch[0])} .. {_pct(s.notch[1])}"
        rows.append((m, str(s.n), _pct(s.median), _pct(s.q1), _pct(s.q3), notch, _p(s.p_zero),
                     "n/a" if s.median_abs is None else f"{100 * s.median_abs:.1f} %"))
    head = ("model", "n", "median", "q1", "q3", "notch (95 % CI of the median)", "p (median = 0)", "median |error|")
    if markdown:
        return ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)] + ["| " + " | ".join(r) + " |" for r in rows]
    widths = [max(len(r[k]) for r in rows + [head]) for k in range(len(head))]
    return ["  " + "  ".join(c.rjust(w) if k else c.ljust(w) for k, (c, w) in enumerate(zip(r, widths)))
            for r in [head] + rows]


def body(report: Report, markdown: bool) -> list[str]:
    out = []
    for pool in POOLS:
        if not any(report.errors(m, pool) for m in report.models):
            continue
        out += ["", f"{'## ' if markdown else ''}normalised errors {POOL_WORDS[pool]} (Eqs. 3.26, 6.33)", ""]
        out += stats_table(report, pool, markdown)
    tests = report.tests()
    if tests:
        out += ["", f"{'## ' if markdown else ''}Wilcoxon rank-sum tests (two-sided): p of equal medians of the "
                "errors (the thesis's test), p_abs of equal sizes |error| (equal accuracy)", ""]
        if markdown:
            out += ["| pool | a | b | p | p_abs |", "|---|---|---|---|---|"]
        for t in tests:
            def sig(p):
                return "" if p is None or p >= 0.05 else " *"
            out.append(f"| {t['pool']} | {t['a']} | {t['b']} | {_p(t['p'])}{sig(t['p'])} | "
                       f"{_p(t['p_abs'])}{sig(t['p_abs'])} |" if markdown else
                       f"  {t['pool']:<11} {t['a']} - {t['b']}: p = {_p(t['p'])}{sig(t['p'])}, p_abs = "
                       f"{_p(t['p_abs'])}{sig(t['p_abs'])}")
        out.append(("" if markdown else "  ") + "(* p < 0.05)")
    rank = report.ranking()
    out += ["", f"{'## ' if markdown else ''}ranking (smallest median |error| first)", ""]
    out += [f"{'- ' if markdown else '  '}{p}: {', '.join(r) if r else 'n/a'}" for p, r in rank.items() if r]
    r2 = report.r2()
    sets = sorted({s for m in r2 for s in r2[m]})
    if sets:
        out += ["", f"{'## ' if markdown else ''}R^2 of predicted against measured (linear trend; all recorded "
                "components)", ""]
        if markdown:
            out += ["| set | " + " | ".join(report.models) + " |", "|---|" + "---|" * len(report.models)]
            for s in sets:
                out.append(f"| {s} | " + " | ".join(
                    f"{_num(r2[m][s]['r2'], '.3f')} (slope {_num(r2[m][s]['slope'], '.2f')}, n {r2[m][s]['n']})"
                    for m in report.models) + " |")
        else:
            for s in sets:
                out.append(f"  {s:<19}" + "  ".join(f"{m} {_num(r2[m][s]['r2'], '.3f')} (slope "
                                                    f"{_num(r2[m][s]['slope'], '.2f')})" for m in report.models))
    if report.power:
        out += ["", f"{'## ' if markdown else ''}power: records needed to tell two models apart (p < "
                f"{report.power[0]['alpha']:g} in {100 * report.power[0]['target']:.0f} % of resampled data sets)",
                ""]
        for p in report.power:
            need = p["records_needed"]
            poses = "" if need is None else f" (about {need / p['records_per_pose']:.0f} poses at "
            poses += "" if need is None else f"{p['records_per_pose']:.0f} records per pose)"
            line = (f"{p['pool']}: {p['a']} - {p['b']}: " +
                    (f"{need} records{poses}" if need is not None else
                     f"not reached with {max(int(k) for k in p['power'])} records") +
                    "; power " + ", ".join(f"{k}: {v:.2f}" for k, v in p["power"].items()))
            out.append(("- " if markdown else "  ") + line)
    return out


def report_text(report: Report) -> str:
    return "\n".join(summary_lines(report) + body(report, False)) + "\n"


def report_markdown(report: Report, figures: dict) -> str:
    out = [f"# Validation of {report.model}", ""]
    if any("synthetic" in c.lower() for c in report.comments):
        out += ["**The data are synthetic** (" + report.comments[0].rstrip(".") + ").", ""]
    out += [f"- {line}" for line in summary_lines(report, True)]
    out += body(report, True)
    for caption, name in figures.items():
        out += ["", f"## {caption}", "", f"![{caption}]({name})"]
    out += ["", "Generated by `pm2e validate`; every number is in report.json. Method: docs/validation.md.", ""]
    return "\n".join(out)


def report_json_text(report: Report) -> str:
    return json.dumps(report.as_json(), indent=2, allow_nan=False) + "\n"


#: the command whose report folders write_report writes (named in the folder's marker, files.REPORT_MARKER)
COMMAND = "pm2e validate"


def write_report(directory: str | os.PathLike, report: Report, title: str = "") -> list[str]:
    """report.md, report.json and the figures in ``directory``, a new folder or an earlier report of
    ``pm2e validate``, replaced whole (:func:`pm2e_pin.files.atomic_directory`: a failure leaves it as
    it was)."""
    from . import plots
    with atomic_directory(directory, COMMAND) as folder:
        figures = {}
        for caption, name, plot in (("Box plots of the normalised errors", "boxplot.png", plots.box_plot),
                                    ("Predicted against measured", "scatter.png", plots.scatter_plot)):
            png = io.BytesIO()
            if plot(report, png, title):
                folder.write(name, png.getvalue())
                figures[caption] = name
        folder.write("report.json", report_json_text(report))
        folder.write("report.md", report_markdown(report, figures))
        names = sorted(folder.names)
    return names
