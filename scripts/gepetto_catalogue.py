#!/usr/bin/env python3
"""Run every robot of a folder of Gepetto's example-parallel-robots through pm2e, as a user would, and
write docs/gepetto-catalogue.md: per robot its loops, motors, mobility and result (K or C, or the
refusal pm2e gives).

    python scripts/gepetto_catalogue.py FOLDER [--source TEXT] [--motor-stiffness K] [-o docs/gepetto-catalogue.md]

FOLDER holds one sub-folder per robot, each with ``robot.urdf`` and ``robot.yaml`` (the catalogue's
``robots/NAME``), and optionally ``SOURCE.txt``: one line saying where the files came from, shown in
the page. Each robot is run with the pm2e command line: ``pm2e info`` and ``pm2e stiffness
ROBOT/robot.urdf --joint-stiffness MOTOR=K,... --loading none`` (``--ee-link foot`` for the legs, whose
end link is named ``foot``, or the link given by ``--ee-link ROBOT=LINK``), and ``--compliance`` where K
is infinite (an end-effector with fewer freedoms than six). Every motor gets the same stiffness K (N m/rad,
N/m for a prismatic one): the catalogue gives none. ``--source`` says in the page where the files came
from (repository, commit, what was left out). The page is written atomically.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from pm2e_pin.errors import Pm2eError  # noqa: E402
from pm2e_pin.files import write_atomic  # noqa: E402
from pm2e_pin.formats.gepetto import EFFECTOR_NAMES, read_closures  # noqa: E402

OUT = ROOT / "docs" / "gepetto-catalogue.md"
LEG_END = "foot"  # the end link of the catalogue's legs, where no link is named effector or eff


@dataclass
class Row:
    robot: str
    loops: str
    motors: str
    mobility: str
    result: str
    command: str
    source: str = ""


def pm2e(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pm2e_pin", *args], capture_output=True, text=True,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, timeout=1800)


def refusal(out: subprocess.CompletedProcess, folder: Path) -> str:
    """pm2e's one error line, the folder's path left out."""
    line = (out.stderr.strip().splitlines() or ["(no message)"])[-1]
    return line.replace(str(folder) + "/", "").replace(str(folder.parent) + "/", "")


def matrix_summary(data: dict, key: str) -> str:
    """The diagonal of K or C at the reference point, translations and rotations apart, with units."""
    M = np.array(data[key], dtype=float)
    axes = data["axes"]
    diag = {a: M[i, i] for i, a in enumerate(axes)}
    big = max(abs(v) for v in diag.values())  # round-off (1e-17 beside 1e-5, SI units) is printed as 0
    diag = {a: (0.0 if abs(v) < 1e-9 * big else v) for a, v in diag.items()}
    if key == "K":
        trans = ", ".join(f"{diag[a]:.3g}" for a in ("x", "y", "z") if a in diag)
        rot = ", ".join(f"{diag[a]:.3g}" for a in ("rx", "ry", "rz") if a in diag)
        return f"K: K_xx, K_yy, K_zz = {trans} N/m; K_rx, K_ry, K_rz = {rot} N m/rad"
    s = np.linalg.eigvalsh(M)
    rank = int((s > 1e-9 * max(abs(s).max(), 1e-300)).sum())
    trans = ", ".join(f"{diag[a]:.3g}" for a in ("x", "y", "z") if a in diag)
    rot = ", ".join(f"{diag[a]:.3g}" for a in ("rx", "ry", "rz") if a in diag)
    return (f"K infinite (the end-effector has {rank} freedoms); C of rank {rank}: C_xx, C_yy, C_zz = {trans} m/N; "
            f"C_rx, C_ry, C_rz = {rot} rad/(N m)")


def run_robot(folder: Path, k: float, ee_link: str | None = None) -> Row:
    row = run_commands(folder, k, ee_link)
    notes = folder / "SOURCE.txt"  # where the fetched files came from, if the folder says
    row.source = notes.read_text().strip() if notes.is_file() else ""
    return row


def run_commands(folder: Path, k: float, ee_link: str | None = None) -> Row:
    urdf, yaml = folder / "robot.urdf", folder / "robot.yaml"
    try:
        spec = read_closures(str(yaml))
    except Pm2eError as exc:
        return Row(folder.name, "?", "?", "-", f"refused: {exc}", "")
    types = spec["type"]
    loops = f"{len(types)} ({', '.join(f'{types.count(t)} x {t}' for t in sorted(set(types)))})" if types else "0"
    motors = f"{len(spec['name_mot'])}"
    links = urdf.read_text(errors="replace")
    ee = [] if any(f'<link name="{n}"' in links for n in EFFECTOR_NAMES) else ["--ee-link", LEG_END]
    ee = ["--ee-link", ee_link] if ee_link else ee  # a robot whose end link is neither (given with --ee-link)
    stiff = ["--joint-stiffness", ",".join(f"{m}={k:g}" for m in spec["name_mot"])]
    shown = (f"pm2e stiffness {folder.name}/robot.urdf --joint-stiffness <each motor>={k:g} --loading none"
             + (f" --ee-link {ee[1]}" if ee else ""))
    info = pm2e("info", str(urdf), *stiff, *ee)
    if info.returncode != 0:
        return Row(folder.name, loops, motors, "-", f"refused: `{refusal(info, folder)}`{pinocchio_verdict(urdf)}",
                   shown)
    mobility = next((line.removeprefix("mobility: ") for line in info.stdout.splitlines()
                     if line.startswith("mobility:")), "-")
    if mobility.startswith("not computed"):  # the home pose is refused: say why once, in the result
        mobility = "-"
    out = pm2e("stiffness", str(urdf), *stiff, *ee, "--loading", "none", "--json")
    if out.returncode == 0:
        warnings = [line.strip() for line in out.stderr.splitlines() if "warning" in line]  # e.g. K singular
        check = f" ({singular_check(urdf, spec['name_mot'], ee)})" if any("singular" in w for w in warnings) else ""
        return Row(folder.name, loops, motors, mobility, matrix_summary(json.loads(out.stdout), "K")
                   + "".join(f" (`{w}`)" for w in warnings) + check, shown)
    without_k = refusal(out, folder)  # K infinite (fewer freedoms) or not defined: the compliance may be
    out = pm2e("stiffness", str(urdf), *stiff, *ee, "--loading", "none", "--compliance", "--json")
    shown += " --compliance"
    if out.returncode != 0:
        second = refusal(out, folder)
        text = f"refused: `{without_k}`" + (f"; with --compliance: `{second}`" if second != without_k else "")
        if "cannot close" in without_k:
            text += f" ({closest_closure(urdf, spec['name_mot'], ee)})"
        elif "outside its limits" in without_k:  # does any closed configuration respect the file's limits?
            lifted = closest_closure(urdf, spec["name_mot"], ee)
            lifted = ("with the limits lifted the same solve closes every loop: the file's limits, not the assembly, "
                      "refuse it") if lifted.startswith("an independent least-squares solve closes") else \
                f"with the limits lifted: {lifted}"
            text += f" ({closest_closure(urdf, spec['name_mot'], ee, within_limits=True)}; {lifted})"
        return Row(folder.name, loops, motors, mobility, text, shown)
    return Row(folder.name, loops, motors, mobility, matrix_summary(json.loads(out.stdout), "C"), shown)


def pinocchio_verdict(urdf: Path) -> str:
    """What Pinocchio's own URDF parser (urdfdom, which reports on the standard error) says of a file pm2e
    refuses to read: its refusal too, or nothing."""
    code = "import sys, pinocchio; pinocchio.buildModelFromUrdf(sys.argv[1])"
    out = subprocess.run([sys.executable, "-c", code, str(urdf)], capture_output=True, text=True)
    if out.returncode == 0:
        return ""
    said = next((line.split("Error:", 1)[1].strip() for line in out.stderr.splitlines() if "Error:" in line),
                "it raises")
    return f" (Pinocchio's own URDF parser refuses the file too: {said})"


def closest_closure(urdf: Path, motors: list, ee: list, within_limits: bool = False) -> str:
    """For a robot whose loops pm2e cannot close: the loops' residuals at the closest configuration an
    independent solver finds (scipy's least squares over every joint, from the neutral configuration;
    weld: |log6| of the relative placement, ball: the distance), as a check that the refusal is the
    file's and not the assembly's. ``within_limits``: every joint kept inside the limits the file
    gives (those without limits free), for a robot refused because a joint would leave them."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    from pm2e_pin.formats import load_mechanism
    from pm2e_pin.model.extension import JointRole
    mech = load_mechanism(urdf, joint_stiffness={m: JointRole(m, "actuated", 1.0) for m in motors},
                          end_effector_link=ee[1] if ee else None)
    model, data = mech.model, pin.Data(mech.model)

    def residuals(v):
        pin.framesForwardKinematics(model, data, pin.integrate(model, pin.neutral(model), v))
        out = []
        for cl in mech.closures:
            a, b = data.oMf[cl.frame_a], data.oMf[cl.frame_b]
            out.append(pin.log6(a.actInv(b)).vector if cl.kind == "weld" else a.translation - b.translation)
        return np.concatenate(out)

    bounds = (-np.inf, np.inf)
    if within_limits and model.nq == model.nv:  # the limits as Pinocchio reads them (coordinates, nq = nv)
        lo, hi = model.lowerPositionLimit - pin.neutral(model), model.upperPositionLimit - pin.neutral(model)
        free = ~(np.isfinite(lo) & np.isfinite(hi) & (lo < hi))
        lo[free], hi[free] = -np.inf, np.inf
        bounds = (lo, hi)
    fit = least_squares(residuals, np.clip(np.zeros(model.nv), *bounds), bounds=bounds, xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, max_nfev=5000)
    worst, start = [], 0
    for cl in mech.closures:
        n = 6 if cl.kind == "weld" else 3
        worst.append((float(np.linalg.norm(fit.fun[start:start + n])), cl.name))
        start += n
    open_loops = [f"{name} {gap:.2g}" for gap, name in sorted(worst, reverse=True) if gap > 1e-6]
    how = "every joint within the file's limits" if within_limits else "every joint free"
    return (f"an independent least-squares solve from the neutral configuration (scipy, {how}) "
            f"leaves {len(open_loops)} of {len(worst)} loops open too: " + ", ".join(open_loops[:4])
            + (" ..." if len(open_loops) > 4 else "")) if open_loops else \
        "an independent least-squares solve closes every loop: the assembly's refusal is doubtful"


def singular_check(urdf: Path, motors: list, ee: list) -> str:
    """For a K that pm2e calls singular: an independent look at the assembled pose from Pinocchio's own
    frame Jacobians (LOCAL_WORLD_ALIGNED; the frames of each closure coincide there): the closure
    Jacobian's rank (SVD), the motions that keep the loops closed, those of them with every motor still,
    and the end-effector twists they give. A twist there is a direction K cannot resist to first order;
    whether the mechanism can move along it at finite amplitude is checked by least squares (motors
    still, the end-effector moved by e along it): a residual growing as e^2 is a freedom of the first
    order only (a singular pose, second-order rigid)."""
    import pinocchio as pin
    from scipy.optimize import least_squares

    from pm2e_pin.formats import load_mechanism
    from pm2e_pin.kinematics.assembly import home_configuration
    from pm2e_pin.model.extension import JointRole
    mech = load_mechanism(urdf, joint_stiffness={m: JointRole(m, "actuated", 1.0) for m in motors},
                          end_effector_link=ee[1] if ee else None)
    model, data, q = mech.model, pin.Data(mech.model), home_configuration(mech).q
    closures = [c for c in mech.closures if c.frame_a != c.frame_b and not c.name.endswith("__pm2e_cut")]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = [pin.getFrameJacobian(model, data, c.frame_b, lwa) - pin.getFrameJacobian(model, data, c.frame_a, lwa)
         for c in closures]
    Jc = np.vstack([Jk[: 6 if c.kind == "weld" else 3] for Jk, c in zip(J, closures)])
    _, s, Vt = np.linalg.svd(Jc)
    rank = int((s > 1e-10 * s[0]).sum())
    N = Vt[rank:].T  # the motions that keep every loop closed
    mot = [model.joints[model.getJointId(m)].idx_v for m in motors]
    _, sm, Vm = np.linalg.svd(N[mot])
    still = N @ Vm[int((sm > 1e-10 * sm[0]).sum()):].T  # those with every motor still
    fid = model.getFrameId(mech.end_effector.link, pin.BODY)
    Jf = pin.getFrameJacobian(model, data, fid, lwa) @ still
    _, sf, Vf = np.linalg.svd(Jf)
    t = Jf @ Vf[0] / np.linalg.norm(Jf @ Vf[0])
    M0 = data.oMf[fid].copy()
    others = [i for i in range(model.nv) if i not in mot]

    def gap(e):
        target = pin.SE3(pin.exp6(pin.Motion(e * t)).rotation @ M0.rotation, M0.translation + e * t[:3])

        def res(v):
            dv = np.zeros(model.nv)
            dv[others] = v
            pin.framesForwardKinematics(model, data, pin.integrate(model, q, dv))
            out = [pin.log6(data.oMf[c.frame_a].actInv(data.oMf[c.frame_b])).vector if c.kind == "weld"
                   else data.oMf[c.frame_b].translation - data.oMf[c.frame_a].translation for c in closures]
            return np.concatenate(out + [pin.log6(data.oMf[fid].actInv(target)).vector])
        return float(np.linalg.norm(least_squares(res, np.zeros(len(others)), xtol=1e-15, ftol=1e-15, gtol=1e-15,
                                                  max_nfev=2000).fun))
    gaps = {e: gap(e) for e in (1e-2, 1e-3, 1e-4)}
    moving = int((sf > 1e-9 * max(sf[0], 1e-300)).sum())
    return (f"checked from Pinocchio's frame Jacobians at the assembled pose: the {len(closures)} closures give "
            f"{Jc.shape[0]} equations of rank {rank} on {model.nv} joint coordinates, so {N.shape[1]} motions keep the "
            f"loops closed; with the {len(motors)} motors still, {still.shape[1]} remain, of which {moving} "
            f"move{'s' if moving == 1 else ''} the end-effector (twist singular values "
            + ", ".join(f"{v:.2g}" for v in sf) + "; the moving one is the direction pm2e names): K's rank is "
            f"{6 - moving} to first order. Moved by e along it with the motors still, the loops stay open by "
            + ", ".join(f"{g:.2g} (e = {e:g})" for e, g in gaps.items())
            + (": as e^2, a freedom of the first order only (the home pose is singular; finite differences with a "
               "finite step see the second-order stiffening)" if 50 < gaps[1e-3] / max(gaps[1e-4], 1e-300) < 200 else
               ": not as e^2 (see the numbers)"))


def code_version() -> str:
    """The pm2e-pin commit the page is made with (and whether the work tree had changes)."""
    git = ["git", "-C", str(ROOT)]
    head = subprocess.run([*git, "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run([*git, "status", "--porcelain", "pm2e_pin"], capture_output=True, text=True).stdout.strip()
    return (head or "unknown") + (" with changes to pm2e_pin not committed" if dirty else "")


def page(rows: list[Row], source: str, k: float, skipped: list) -> str:
    ok = sum(not r.result.startswith("refused") for r in rows)
    lines = [
        "# Gepetto's example-parallel-robots in pm2e",
        "",
        "<!-- generated by scripts/gepetto_catalogue.py: do not edit, run the script -->",
        "",
        f"Each robot of the catalogue ({source}) run through the pm2e command line as a user would: "
        "`pm2e info` and `pm2e stiffness ROBOT/robot.urdf --joint-stiffness MOTOR=K,... --loading none`, with "
        "`--compliance` where K is infinite, `--ee-link foot` for the legs (their end link is `foot`; the "
        f"others name theirs `effector` or `eff`). Every motor (`name_mot`) has the same stiffness, {k:g} N m/rad "
        "(N/m for a prismatic motor): the catalogue gives none, and the other joints have none. Gepetto's loader "
        "replaces the joints of `joint_name` by spherical ones; pm2e does the same with three revolutes about the "
        "joint's axes (`NAME_X`, `NAME_Y`, `NAME_Z`). The loops are open as drawn: the home pose is the closed "
        "configuration nearest the neutral one (assembly from it, nothing held). `none` is the loading: with no "
        "load and the motors at rest there, `exact` adds nothing to it, and `thesis` needs legs from body to body, "
        "which most of these mechanisms are not. K (or C, where the end-effector has fewer than six freedoms) is "
        "at the end-effector's reference point, world axes; the mobility line is `pm2e info`'s, with the closure "
        "equations that are redundant (a 6d weld on a planar loop has three).",
        "",
        f"{ok} of {len(rows)} robots give K or C; the others are refused by name, with pm2e's message (its line "
        "numbers are those of the files run, which may be copies).",
        "",
        f"Made with `python scripts/gepetto_catalogue.py FOLDER --source TEXT` on the fetched robots, pm2e-pin "
        f"at commit {code_version()}.",
        "",
        "| robot | loops | motors | mobility at home | result |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r.robot} | {r.loops} | {r.motors} | {r.mobility} | {r.result.replace('|', '/')} |")
    if skipped:
        lines += ["", "Not run (the catalogue's robots that were not fetched):", ""]
        lines += [f"- {item}" for item in skipped]
    lines += ["", "The files and the commands, per robot:", ""]
    lines += [f"- {r.robot}: {r.source + '; ' if r.source else ''}`{r.command}`" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("folder", type=Path, help="a folder with one sub-folder per robot (robot.urdf + robot.yaml)")
    p.add_argument("--source", default="Gepetto/example-parallel-robots",
                   help="where the files came from, said in the page")
    p.add_argument("--motor-stiffness", type=float, default=100.0, help="every motor's stiffness (default 100)")
    p.add_argument("--skipped", action="append", default=[], metavar="TEXT",
                   help="a robot of the catalogue that was not fetched, and why (said in the page; repeatable)")
    p.add_argument("--ee-link", action="append", default=[], metavar="ROBOT=LINK",
                   help="the end-effector link of a robot whose end link is not named foot, effector or eff "
                        "(repeatable)")
    p.add_argument("-o", "--out", type=Path, default=OUT)
    args = p.parse_args(argv)
    ee_links = dict(item.split("=", 1) for item in args.ee_link)
    robots = sorted(d for d in args.folder.iterdir() if (d / "robot.urdf").is_file() and (d / "robot.yaml").is_file())
    rows = []
    for d in robots:
        rows.append(run_robot(d, args.motor_stiffness, ee_links.get(d.name)))
        print(f"{d.name}: {rows[-1].result}", flush=True)
    write_atomic(args.out, page(rows, args.source, args.motor_stiffness, args.skipped), "catalogue page")
    return 0


if __name__ == "__main__":
    sys.exit(main())
