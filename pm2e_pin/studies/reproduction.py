"""``pm2e reproduce``: every model-derived result the thesis prints, recomputed from the bundled
model files and set beside the printed value.

An item (an equation, a table, a section's figures) has entries: what is printed (as text, so
that its precision is known, :mod:`.published`), what the package computes, and whether the two
agree to the printed digits. Its status is ``reproduced`` (every printed entry agrees),
``documented-difference`` (the ones that do not are listed in :mod:`.published` with the value
the package computes instead, and that value still comes out) or ``regressed`` (anything else).
``docs/thesis-reproduction.md`` is :func:`.reproduction_report.to_markdown` of :func:`reproduce`.
"""
from __future__ import annotations

import math
import os
import tempfile
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import Pm2eError
from ..kinematics.assembly import assemble
from ..labelled import unit_of, wrench_unit
from ..model.mechanism import Mechanism, load_native_mechanism
from ..statics.cartesian import stiffness
from ..statics.options import AnalysisOptions
from ..statics.pm2e import static_wrenches
from . import published as P
from .thresholds import minimum_diagonal, thresholds

ROUND_OFF = 1e-12  # relative to a matrix's largest entry: what is shown as 0

STATUSES = ("reproduced", "documented-difference", "regressed")
THESIS = AnalysisOptions()  # the thesis's analysis: loading thesis, structural compliance, at the EE
EXACT = AnalysisOptions(loading="exact")


@dataclass
class Entry:
    name: str
    computed: float
    unit: str
    printed: str | None = None  # as printed; None: computed for comparison only
    agrees: bool | None = None
    documented: str | None = None  # the reason, where a printed value is documented not to come out
    decimals: int | None = None  # decimals to show (the documented value's), if more than printed


@dataclass
class Item:
    item: str
    source: str
    entries: list = field(default_factory=list)
    agree: str = ""
    status: str = ""
    note: str = ""
    layout: dict = field(default_factory=dict)  # how the markdown arranges the entries (not in the JSON)

    def as_json(self) -> dict:
        d = asdict(self)
        d.pop("layout")
        for e in d["entries"]:
            e.pop("decimals")
        return d


def judge(item: Item, what: str = "entries") -> Item:
    """Set ``agree`` and ``status`` from the entries."""
    shown = [e for e in item.entries if e.printed is not None]
    ok = sum(1 for e in shown if e.agrees)
    documented = [e for e in shown if not e.agrees and e.documented]
    bad = [e for e in shown if not e.agrees and not e.documented]
    item.agree = f"{ok} of {len(shown)} {what} to the printed digits"
    if documented:
        item.agree += f"; {len(documented)} documented difference{'s' if len(documented) > 1 else ''} (" + \
            ", ".join(e.name for e in documented) + ")"
    if bad:
        item.agree += "; differs: " + ", ".join(e.name for e in bad)
    item.status = "regressed" if bad else "documented-difference" if documented else "reproduced"
    return item


def printed_entry(name: str, computed: float, unit: str, printed: str, documented=None,
                  zero_decimals: int | None = None) -> Entry:
    """A computed value against a printed one; ``documented`` (:class:`~.published.DocumentedDifference`)
    accepts a known difference if the documented value still comes out."""
    e = Entry(name, float(computed), unit, printed, P.agrees(computed, printed, zero_decimals))
    if not e.agrees and documented is not None and documented.holds(computed):
        e.documented = documented.reason
    if documented is not None:
        e.decimals = documented.decimals
    return e


# ----------------------------------------------------------------------------- the models


def models_dir(explicit: str | os.PathLike | None = None) -> Path:
    """The bundled ``models/``: ``explicit``, else ``./models``, else the source tree's."""
    candidates = [Path(explicit)] if explicit else [Path("models"), Path(__file__).resolve().parents[2] / "models"]
    for d in candidates:
        if (d / "mechanism_I.urdf").is_file():
            return d
    raise Pm2eError(str(candidates[0]), None, "the bundled model files are not there (run from a clone of "
                    "pm2e-pin, or give --models DIR)")


class Models:
    """The bundled mechanisms, loaded once, and their assembled poses."""

    def __init__(self, directory: Path):
        self.directory = directory
        self._mech: dict = {}
        self._cfg: dict = {}

    def mech(self, name: str) -> Mechanism:
        if name not in self._mech:
            self._mech[name] = load_native_mechanism(self.directory / name)
        return self._mech[name]

    def cfg(self, name: str, pose: str):
        if (name, pose) not in self._cfg:
            self._cfg[name, pose] = assemble(self.mech(name), pose)
        return self._cfg[name, pose]

    def K(self, name: str, pose: str, options: AnalysisOptions):
        """K of the model ``name`` at its pose ``pose`` with ``options`` (:class:`AnalysisOptions`)."""
        return stiffness(self.mech(name), self.cfg(name, pose), options).K


# ----------------------------------------------------------------------------- items


def matrix_item(models: Models, pm: P.PrintedMatrix) -> Item:
    K = models.K(pm.model, pm.pose, AnalysisOptions(loading=pm.loading, structural=pm.structural,
                                                    moment_arm=pm.moment_arm, frame=pm.frame))
    printed = pm.rows
    zeros = P.finest_decimals(printed)
    item = Item(pm.item, f"`{pm.model}`, pose `{pm.pose}`, `{pm.options}`",
                layout={"kind": "matrix", "rows": list(K.rows), "cols": list(K.cols)})
    for i, row in enumerate(printed):
        for j, text in enumerate(row):
            r, c = K.rows[i], K.cols[j]
            item.entries.append(printed_entry(f"K[{r},{c}]", K.values[i, j], unit_of(r, c), text,
                                              pm.misprints.get((i, j)), zeros))
    return judge(item)


def _note_3_28(models: Models, item: Item) -> None:
    exact = models.K("mechanism_I.urdf", "I-a", EXACT)["rz", "rz"]
    item.entries.append(Entry("K[rz,rz], loading exact", exact, "N m/rad"))
    item.note = (f"The thesis's loading term differentiates each leg's wrench with its attachment vector a_i held "
                 f"constant (docs/loading-term.md); the exact derivative of the equilibrium wrench gives "
                 f"K[rz,rz] = {exact:.4f} N m/rad instead of {item.entries[0].computed:.4f}.")


def _note_3_29(models: Models, item: Item) -> None:
    item.note = ("Without structural compliance (Eq. 3.18: zero stiffness in the constrained directions). Three "
                 "entries are taken as misprints: " + "; ".join(
                     f"{e.name} = {e.computed:.3f} (printed {e.printed})" for e in item.entries if e.documented) +
                 f"; {P.EQ_3_29_MISPRINT}.")


def _note_3_30(models: Models, item: Item) -> None:
    mech, cfg = models.mech("mechanism_II.urdf"), models.cfg("mechanism_II.urdf", "II-a")
    polar = stiffness(mech, cfg, THESIS).K["y", "y"]
    venant = stiffness(mech, cfg, THESIS.replace(torsion="saint-venant")).K["y", "y"]
    item.entries.append(Entry("K[y,y], torsion saint-venant", venant, "N/m"))
    item.note = (f"The links' torsion with the polar moment I_x, as Eq. 3.12 prints it (`torsion=\"polar\"`); with "
                 f"the Saint-Venant torsion constant of the 3 x 16 mm bar, the physical value, K[y,y] is "
                 f"{venant:.1f} N/m instead of {polar:.1f} ({(venant / polar - 1) * 100:+.0f} %; "
                 "docs/structural-compliance.md).")


def _note_4_35(models: Models, item: Item) -> None:
    """The base points b_4 = b_5 as printed (y = 0.06062) against the exact equilateral value."""
    src = (models.directory / "griffis_duffy_6ups.urdf").read_text()
    exact_y = 0.07 * math.sin(math.pi / 3)
    edited = src.replace('xyz="0.035 0.06062 0"', f'xyz="0.035 {exact_y!r} 0"')
    if edited == src:
        raise Pm2eError(str(models.directory / "griffis_duffy_6ups.urdf"), None, "base points b_4, b_5 not found")
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "griffis_duffy_6ups.urdf"
        f.write_text(edited)
        mech = load_native_mechanism(f)
        K = stiffness(mech, assemble(mech, "GD"), THESIS.replace(moment_arm="base")).K
    value = K["rx", "y"]
    item.entries.append(Entry("K[rx,y] with b_4,y = b_5,y = u sin 60 deg", value, "N m/m"))
    printed = next(e for e in item.entries if e.name == "K[rx,y]")
    item.note = (f"The base points b_4 = b_5 are used as printed in Sect. 4.3.2, y = 0.06062 m: with the exact "
                 f"equilateral value u sin 60 deg = {exact_y:.7f} m, K[rx,y] is {value:.3f} and rounds to "
                 f"{round(value):.0f} where the thesis prints {printed.printed} (with the printed value: "
                 f"{printed.computed:.3f}). Moment arm from the base point b_i (Sect. 4.2.3), the inconsistent "
                 "model with which Griffis and Duffy got their asymmetric matrix.")


def chopped(value: float, scale: float) -> float:
    """``value``, or 0 where it is round-off against ``scale`` (the largest entry of its matrix):
    a computed zero is shown as 0, not as a sign-changing 1e-15."""
    return 0.0 if abs(value) <= ROUND_OFF * abs(scale) else float(value)


def _note_6_34(models: Models, item: Item) -> None:
    exact = models.K("mechanism_III.urdf", "III-a", EXACT.replace(frame="measurement"))
    pairs = [("e1.x", "e1.x"), ("e1.x", "e2.x"), ("e1.y", "e1.y"), ("e1.y", "e2.y"), ("e1.rz", "e1.rz")]
    scale = float(np.abs(exact.values).max())
    for r, c in pairs:
        item.entries.append(Entry(f"K[{r},{c}], loading exact", chopped(exact[r, c], scale), unit_of(r, c)))
    thesis = {e.name: e.computed for e in item.entries}
    item.note = ("The thesis holds the end-effector serial chains' twists at their end on EE2 (THESIS-NOTES), "
                 "which gives EE1, and only EE1, rotational entries. No moment reaches the jaws (revolutes at "
                 "p_e), and the exact K has none; it is stiffer in the translations: " + ", ".join(
                     f"K[{r},{c}] {exact[r, c]:.1f} against {thesis[f'K[{r},{c}]']:.1f}" for r, c in pairs[:4]) +
                 " (N/m), the direction of the underestimation the thesis measured (docs/validation.md). The "
                 "measurement frames of Mechanism III are the EE frames (h_s = 0, Sect. 6.3.2).")


def _note_6_35(models: Models, item: Item) -> None:
    tie = next(e for e in item.entries if e.name == "K[e1.y,e1.y]")
    item.note = (f"K[e1.y,e1.y] = {tie.computed:.4f} N/m, k/2 of the 221 N/m springs: an exact tie, printed "
                 f"{tie.printed} (either rounding is accepted).")


MATRIX_NOTES = {"Eq. 3.27": lambda m, i: setattr(i, "note", "J_e^-T K_qe J_e^-1 (Eq. 3.9), no loading term."),
                "Eq. 3.28": _note_3_28, "Eq. 3.29": _note_3_29, "Eq. 3.30": _note_3_30,
                "Eq. 4.32": lambda m, i: setattr(i, "note", "The spring's moment arm from the platform point "
                                                "(the consistent model); reference point: the platform point "
                                                "that coincides with the origin (Sect. 4.2.1)."),
                "Eq. 4.33": lambda m, i: setattr(i, "note", "Moment arm from the base point b_i (Sect. 4.2.3): "
                                                "the inconsistent model that gives the asymmetric matrix."),
                "Eq. 4.34": lambda m, i: setattr(i, "note", "ZXZ angles (pi/2, 3 pi/4, 0.9553) as URDF "
                                                "roll-pitch-yaw; reference point at the origin."),
                "Eq. 4.35": _note_4_35, "Eq. 6.34": _note_6_34, "Eq. 6.35": _note_6_35}


def _same_turn(value: float, reference: float) -> float:
    """``value`` moved by whole turns next to ``reference`` (joint angles are compared modulo 2 pi)."""
    return reference + math.remainder(value - reference, 2 * math.pi)


def joints_item(models: Models, item: str, model: str, expected: dict, note: str, layout_cols: list[str],
                digits: int | None = None, documented: dict | None = None) -> Item:
    """Joint values against printed ones (``digits=None``: ``expected`` holds printed text) or
    against the thesis's closed form evaluated to ``digits`` decimals."""
    mech = models.mech(model)
    out = Item(item, f"`{model}`, " + ", ".join(f"`{p}`" for p in sorted({k[0] for k in expected})),
               note=note, layout={"kind": "joints", "cols": layout_cols})
    for (pose, chain, k), want in expected.items():
        cfg = models.cfg(model, pose)
        j = mech.chain(chain).joints[k]
        value = float(cfg.q[j.idx_q])
        text = want if digits is None else f"{want:.{digits}f}"
        if j.kind == "revolute":
            value = _same_turn(value, float(text))
        out.entries.append(printed_entry(f"{pose} {chain} {layout_cols[k]}", value, "rad" if j.kind == "revolute"
                                         else "m", text, (documented or {}).get((chain, k))))
    return judge(out, "joint values")


def joint_items(models: Models) -> list[Item]:
    app_a = {(pose, f"leg{i}", k): v for pose, (th, x, y) in P.TABLE_3_1.items()
             for i, qs in enumerate(P.app_a_inverse_kinematics(th, x, y), start=1) for k, v in enumerate(qs)}
    app_b = {(pose, f"leg{i}", k): v for pose, pz in P.TABLE_3_2.items() for i in (1, 2, 3)
             for k, v in enumerate(P.app_b_joint_angles(pz))}
    gd3 = {("GD", leg, k): v for leg, qs in P.SECT_4_3_1_JOINTS.items() for k, v in enumerate(qs)}
    gd6 = {("GD", leg, k): v for leg, qs in P.SECT_4_3_2_JOINTS.items() for k, v in enumerate(qs)}
    closed = "The thesis prints the closed-form inverse kinematics; it is evaluated with the printed parameters " \
             "({}) to 6 decimals and compared with the assembled joints (angles modulo 2 pi)."
    return [
        joints_item(models, "App. A.1", "mechanism_I.urdf", app_a, closed.format("Table A.1, |a_i| = 38 mm") +
                    " All poses of Table 3.1.", ["q1", "q2", "q3"], digits=6),
        joints_item(models, "App. B", "mechanism_II.urdf", app_b, closed.format("l_1, l_2, L_B, L_A, h_B, h_E") +
                    " All poses of Table 3.2.", ["q1", "q2", "q3"], digits=6),
        joints_item(models, "Sect. 4.3.1", "griffis_duffy_3rpr.urdf", gd3, "Joint values printed to 4 decimals "
                    "(q_i1 rad, q_i2 m).", ["q1", "q2"]),
        joints_item(models, "Sect. 4.3.2", "griffis_duffy_6ups.urdf", gd6, "Joint values printed to 4 decimals "
                    "(q_i1, q_i2 rad: the U joint; q_i3 m: the spring leg). " + " ".join(
                        f"{chain} q{k + 1}: {d.reason}." for (chain, k), d in P.SECT_4_3_2_DOCUMENTED.items()),
                    ["q1", "q2", "q3"], documented=P.SECT_4_3_2_DOCUMENTED),
    ]


def thresholds_item(models: Models, pt: P.PrintedThresholds) -> Item:
    mech = models.mech(pt.model)
    Ks = [(p, stiffness(mech, models.cfg(pt.model, p), THESIS.replace(frame=pt.frame)).K) for p in pt.poses]
    scale = max(float(np.abs(K.values).max()) for _, K in Ks)
    Ks = [(p, replace(K, values=np.where(np.abs(K.values) <= ROUND_OFF * scale, 0.0, K.values))) for p, K in Ks]
    low = minimum_diagonal(Ks)  # a tie of computed zeros goes to the first pose, not to the round-off
    dm, df = thresholds(low.k_phi, low.k_p, P.RESOLUTIONS)
    frame = "E (reference point, world axes)" if pt.frame == "ee" else "the measurement frames"
    item = Item(pt.item, f"`{pt.model}`, poses {pt.poses[0]} ... {pt.poses[-1]}, `--loading thesis`, K in {frame}",
                layout={"kind": "list"})
    values = {"k_phi_min": (low.k_phi, "N m/rad"), "k_p_min": (low.k_p, "N/m"), "dm": (dm, "N m"), "df": (df, "N")}
    names = {"k_phi_min": "k_phi,min", "k_p_min": "k_p,min", "dm": "dm_thres", "df": "df_thres"}
    for key, (value, unit) in values.items():
        text = getattr(pt, key)
        if text is None:
            item.entries.append(Entry(names[key], value, unit))
        else:
            item.entries.append(printed_entry(names[key], value, unit, text, pt.documented.get(key)))
    judge(item, "figures")
    where = f"k_phi,min at {low.where_phi}, k_p,min at {low.where_p}"
    eps = ", ".join(f"{k} = 1/{1 / v:.0f} {P.RESOLUTION_UNITS[k]}" for k, v in P.RESOLUTIONS.items())
    reasons = "".join(f" {names[k]}: {d.reason}." for k, d in pt.documented.items())
    item.note = (f"{pt.equations} with the resolutions of Eqs. 3.20-3.21 (6.24-6.25): {eps}; {where}."
                 f"{reasons}")
    return item


def table_5_1_item(models: Models) -> Item:
    """The static wrench predictions of Eq. 5.62 at Table 5.1's poses, in the measurement frames."""
    model = "mechanism_IV.urdf"
    mech = models.mech(model)
    item = Item("Table 5.1", f"`{model}`, poses a0 ... f2, `pm2e wrench --frame measurement`",
                layout={"kind": "wrenches"})
    forces, moments = {}, {}
    for pose in P.TABLE_5_1:
        W = static_wrenches(mech, models.cfg(model, pose), "measurement")
        for axis, value in zip(W.axes, W.values):
            item.entries.append(Entry(f"{pose} {axis}", float(value), wrench_unit(axis)))
        forces[pose] = max(abs(W[a]) for a in W.axes if not a.split(".")[-1].startswith("r"))
        moments[pose] = max(abs(W[a]) for a in W.axes if a.split(".")[-1].startswith("r"))
    f_rest = max(v for p, v in forces.items() if p != "a0")
    m_rest = max(v for p, v in moments.items() if p != "a0")
    ratio_f, ratio_m = forces["a0"] / f_rest, moments["a0"] / m_rest
    item.entries.insert(0, Entry("a0: largest force / largest force elsewhere", ratio_f, "-",
                                 "approximately zero", ratio_f < 0.03))
    item.entries.insert(1, Entry("a0: largest moment / largest moment elsewhere", ratio_m, "-",
                                 "approximately zero", ratio_m < 0.03))
    judge(item, "claims")
    item.agree = item.agree.replace("to the printed digits", "(below 3 %)")
    item.note = ("The thesis prints no predicted wrench values (Figs. 5.7-5.9 are not in the text) but says that "
                 f"the net wrench at a0 is approximately zero (Sect. 5.6.2): legs 1 and 3 are torque-free there, "
                 f"so a0's largest force is {forces['a0']:.4f} N against {f_rest:.3f} N elsewhere. Measured "
                 f"against these predictions the thesis reports {P.MEASURED['Table 5.2']} (`pm2e validate "
                 "--static`).")
    return item


def reproduce(directory: str | os.PathLike | None = None) -> list[Item]:
    """Every item, in the order of the thesis."""
    models = Models(models_dir(directory))
    items = []
    for pm in P.MATRICES:
        item = matrix_item(models, pm)
        MATRIX_NOTES[pm.item](models, item)
        items.append(item)
    items += joint_items(models)
    items += [thresholds_item(models, pt) for pt in P.THRESHOLDS]
    items.append(table_5_1_item(models))
    order = ["Eq. 3.27", "Eq. 3.28", "Eq. 3.29", "Eq. 3.30", "Sect. 3.3.1", "Sect. 3.3.2", "Eq. 4.32", "Eq. 4.33",
             "Eq. 4.34", "Eq. 4.35", "Sect. 4.3.1", "Sect. 4.3.2", "Table 5.1", "Eq. 6.34", "Eq. 6.35", "Sect. 6.4.1",
             "Sect. 6.4.2", "App. A.1", "App. B"]
    return sorted(items, key=lambda i: order.index(i.item))


# ----------------------------------------------------------------------------- output


def any_regressed(items: list[Item]) -> bool:
    return any(i.status == "regressed" for i in items)


def finite(items: list[Item]) -> bool:
    return all(np.isfinite(e.computed) for i in items for e in i.entries)
