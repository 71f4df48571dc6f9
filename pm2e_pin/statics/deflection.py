"""Deflection of the end-effector(s) under an external wrench: dx = K^-1 w.

Sign convention. K = -dW/dx, W the wrench the chains apply on the end-effector. At the
analysed pose the end-effector is held in equilibrium by whatever balances the chains'
wrench there (zero for an unloaded pose). Adding an external wrench ``w`` (moment about the
reference point and force, world axes, thesis order ``[m; f]``) on the end-effector, the
chains' wrench must change by ``-w``: ``-K dx = -w``, so

    dx = K^-1 w          (twist [dphi; dp] of the reference point, rad and m)

and a force along +x displaces a stiff-diagonal mechanism along +x. Where K is singular (its
condition number, lengths scaled by the mechanism's size, exceeds 1e8) the Moore-Penrose
pseudo-inverse is used and :attr:`Deflection.warning` says so: the part of ``w`` that K
cannot balance is dropped and the directions K does not resist get no displacement.

The displaced mechanism is the end-effector moved by the finite twist ``dx`` at its reference
point (:func:`pm2e_pin.poses.displaced`) and the chains re-assembled there. A direction that
only structural deformation allows (a constrained direction of a lower-mobility chain, e.g.
Mechanism II) cannot be reached by the joints: :func:`deflected_configurations` raises
:class:`~pm2e_pin.errors.PoseError` and the viewer shows the displaced end-effector alone.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import Pm2eError
from ..kinematics.assembly import Configuration, assemble, mechanism_size
from ..labelled import SPATIAL_AXES, LabelledVector, axes_for, is_rotational, twist_unit
from ..model.mechanism import Mechanism
from ..model.poses import Pose, displaced, parse_assignments
from .result import StiffnessResult

#: wrench component names on the command line -> axis labels of the analysis space
WRENCH_NAMES = {"mx": "rx", "my": "ry", "mz": "rz", "fx": "x", "fy": "y", "fz": "z"}
#: a direction whose stiffness (lengths scaled by the mechanism's size) is below this fraction of the
#: stiffest's has none: the round-off of K's computation (1e-16 relative) amplified by its conditioning.
#: A stiff but regular mechanism (a 1e9 N m/rad joint beside 1e3 N m/rad springs: 1e-6) is not singular.
SINGULAR_CONDITION = 1e12


class WrenchError(Pm2eError):
    """An applied wrench is malformed (unknown component, not a number, wrong model)."""


@dataclass(frozen=True)
class Deflection:
    """dx = K^-1 w at the reference point(s), world axes, with the wrench it answers (or, ``solved``,
    the finite displacement to the equilibrium under that wrench)."""

    wrench: LabelledVector  # external wrench on the end-effector(s): N m, N
    twist: LabelledVector  # dx: rad, m
    condition: float  # of K with translations scaled by the mechanism's size
    pseudo_inverse: bool
    warning: str | None = None
    solved: bool = False  # True: ``twist`` is the solved large deflection (pm2e deflect), not K^-1 w

    def text(self, prefix: str = "") -> str:
        """``rz=0.0115 rad  x=0.00397 m  y=0 m``: entries below 1e-12 of the largest print as 0.
        ``prefix`` (``e1.``, ``e2.``): that end-effector's entries only."""
        top = float(np.abs(self.twist.values).max(initial=0.0))
        return "  ".join(f"{a}={0.0 if abs(v) <= 1e-12 * top else v:.4g} {twist_unit(a)}"
                         for a, v in zip(self.twist.axes, self.twist.values) if a.startswith(prefix))


# ----------------------------------------------------------------------------- input


def wrench_names(planar: bool) -> tuple[str, ...]:
    """Component names of a wrench for ``--wrench``: ``mz fx fy`` (planar) or all six."""
    axes = axes_for(planar)
    return tuple(n for n, a in WRENCH_NAMES.items() if a in axes)


def ee_prefix(mech: Mechanism, ee: str) -> str:
    """Axis-label prefix of an end-effector: none for one, ``e1.``, ``e2.`` for a PM2E."""
    names = list(mech.end_effectors)
    return "" if len(names) == 1 else f"e{names.index(ee) + 1}."


def parse_wrench(mech: Mechanism, text: str, where: str = "--wrench", ee: str | None = None,
                 error=WrenchError) -> LabelledVector:
    """``fx=..,fy=..,mz=..`` (N, N m) into a wrench on the axes of one end-effector.

    Omitted components are zero; names outside the analysis space (``fz`` for a planar
    model) are errors (``error``) naming the allowed ones.
    """
    names = wrench_names(mech.planar)
    values = parse_assignments(text, names, where, "wrench component", error)
    prefix = ee_prefix(mech, ee) if ee is not None else ""
    axes = axes_for(mech.planar, prefix)
    by_axis = {prefix + WRENCH_NAMES[n]: v for n, v in values.items()}
    return LabelledVector(np.array([by_axis.get(a, 0.0) for a in axes]), axes)


def applied_wrench(mech: Mechanism, wrench: str | None = None, ee_wrenches: tuple = ()) -> LabelledVector | None:
    """The external wrench from ``--wrench`` or ``--ee1-wrench``/``--ee2-wrench`` text."""
    given = [t for t in ee_wrenches if t]
    if wrench and given:
        raise WrenchError(None, "--wrench", "give --wrench, or --ee1-wrench/--ee2-wrench, not both")
    n_ee = len(mech.end_effectors)
    if given:
        if n_ee != 2:
            raise WrenchError(mech.files, "--ee1-wrench/--ee2-wrench",
                              f"needs a model with two end-effectors (this one has {n_ee}): use --wrench")
        parts = [parse_wrench(mech, t or "", f"--ee{k + 1}-wrench", ee)
                 for k, (ee, t) in enumerate(zip(mech.end_effectors, ee_wrenches))]
        return LabelledVector(np.concatenate([p.values for p in parts]), sum((p.axes for p in parts), ()))
    if wrench is None:
        return None
    if n_ee != 1:
        raise WrenchError(mech.files, "--wrench", f"the model has {n_ee} end-effectors: give --ee1-wrench and "
                          "--ee2-wrench")
    return parse_wrench(mech, wrench)


# ----------------------------------------------------------------------------- analysis


def length_scaling(mech: Mechanism, axes, q: np.ndarray) -> np.ndarray:
    """S = diag(1 for a rotation, the mechanism's size for a translation): S K S is all in N m,
    so that its entries, eigenvalues and condition number compare."""
    length = mechanism_size(mech, q)
    return np.diag([1.0 if is_rotational(a) else length for a in axes])


def _scaled(mech: Mechanism, result) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(S, K' = S K S with lengths scaled by the mechanism's size, its singular values, its condition number)."""
    K = result.K
    S = length_scaling(mech, K.rows, result.configuration.q)
    Ks = S @ K.values @ S
    s = np.linalg.svd(Ks, compute_uv=False)
    return S, Ks, s, float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def stiffness_warning(mech: Mechanism, result) -> str | None:
    """Why K is singular, in words (its free directions), or None: the CLI's warning, as the viewer's."""
    S, Ks, s, cond = _scaled(mech, result)
    if cond <= SINGULAR_CONDITION:
        return None
    rank = int((s > s[0] / SINGULAR_CONDITION).sum()) if s[0] > 0 else 0
    if rank == 0:
        return f"K is zero on {' '.join(result.K.rows)}: no stiffness in any direction"
    free = free_directions(mech, Ks, S, result.K.cols, rank)
    return (f"K is singular (rank {rank} of {len(result.K.cols)}, condition number {cond:.3g}): no stiffness along "
            f"{', '.join(free)}")


def deflection(mech: Mechanism, result: StiffnessResult, wrench: LabelledVector) -> Deflection:
    """dx = K^-1 w (pseudo-inverse with a warning where K is singular).

    For an end-effector with declared directions (:mod:`.subspace`), a wrench on all axes acts
    through its components on them; the others are carried by the end-effector's constraint (said
    in the warning)."""
    K = result.K
    note = None
    if tuple(wrench.axes) != tuple(K.cols) and mech.directions and set(K.cols) <= set(wrench.axes):
        from .subspace import split_vector
        wrench, held = split_vector(mech, wrench)
        names = {a: n for n, a in WRENCH_NAMES.items()}
        carried = [f"{names.get(a, a)}={v:g}" for a, v in zip(held.axes, held.values) if v]
        note = (f"{', '.join(carried)}: along constrained directions, carried by the end-effector's constraint"
                if carried else None)
    if tuple(wrench.axes) != tuple(K.cols):
        raise WrenchError(None, "wrench", f"axes {' '.join(wrench.axes)} do not match K's {' '.join(K.cols)}")
    S, Ks, s, cond = _scaled(mech, result)
    w = np.asarray(wrench.values, dtype=float)
    if cond <= SINGULAR_CONDITION:
        return Deflection(wrench, LabelledVector(np.linalg.solve(K.values, w), K.cols), cond, False, note)
    rank = int((s > s[0] / SINGULAR_CONDITION).sum())
    y = np.linalg.pinv(Ks, rcond=1.0 / SINGULAR_CONDITION) @ S @ w
    y[np.abs(y) <= 1e-12 * np.linalg.norm(S @ w) / s[rank - 1]] = 0.0  # rounding noise of the pseudo-inverse
    dx = S @ y
    return Deflection(wrench, LabelledVector(dx, K.cols), cond, True,
                      singular_warning(mech, K, Ks, S, w, dx, rank, cond))


def singular_warning(mech: Mechanism, K, Ks: np.ndarray, S: np.ndarray, w: np.ndarray, dx: np.ndarray, rank: int,
                     cond: float) -> str:
    """What a singular K means for the deflection: its free directions and the wrench it cannot balance."""
    free = free_directions(mech, Ks, S, K.cols, rank)
    listed = free[0] if len(free) == 1 else f"{', '.join(free[:-1])} and {free[-1]}"
    warning = (f"K is singular (rank {rank} of {len(K.cols)}, condition number {cond:.3g}): no stiffness along "
               f"{listed}; the deflection uses the pseudo-inverse, no displacement along "
               f"{'it' if len(free) == 1 else 'these'}")
    unbalanced = w - K.values @ dx
    tol = 1e-9 * max(np.abs(w).max(), 1e-300)
    ignored = [f"{a}={u:.3g}" for a, u in zip(K.rows, unbalanced) if abs(u) > tol]
    if ignored:
        warning += f", and the part of the wrench K cannot balance ({', '.join(ignored)}) is ignored"
    return warning


def free_directions(mech: Mechanism, Ks: np.ndarray, S: np.ndarray, axes: tuple, rank: int) -> list[str]:
    """The null space of K (lengths scaled, ``Ks = S K S``) in words: each axis that lies in it
    (``e2.rz (ee2's rotation is free)``), then the rest as twists (rad, m), largest entry 1."""
    N = np.linalg.svd(Ks)[2][rank:].T  # orthonormal basis of the null space, scaled coordinates
    inside = [k for k in range(len(axes)) if np.linalg.norm(N[k]) > 1 - 1e-6]
    out = [f"{axes[k]} ({axis_end_effector(mech, axes[k])}'s "
           f"{'rotation' if is_rotational(axes[k]) else 'translation'} is free)" for k in inside]
    E = np.eye(len(axes))[:, inside]
    u, sv, _ = np.linalg.svd(N - E @ (E.T @ N), full_matrices=False)  # what the axes found do not span
    for v in (S @ u[:, sv > 1e-6]).T:
        v = v / v[np.argmax(np.abs(v))]
        terms = [f"{'-' if c < 0 else '+'} {abs(c):.3g} {a}" for c, a in zip(v, axes) if abs(c) > 1e-3]
        out.append(" ".join(terms).removeprefix("+ "))
    return out


def axis_end_effector(mech: Mechanism, axis: str) -> str:
    """The end-effector an axis label belongs to: ``e2.rz`` -> the second, ``rz`` -> the only one."""
    prefix = axis[:axis.rindex(".") + 1] if "." in axis else ""
    return next(ee for ee in mech.end_effectors if ee_prefix(mech, ee) == prefix)


def ee_screw(mech: Mechanism, vector: LabelledVector, ee: str) -> np.ndarray:
    """One end-effector's part of an analysis-space vector as a 6-vector (thesis order).

    Planar vectors (``rz x y``) get zeros in the out-of-plane rows.
    """
    prefix = ee_prefix(mech, ee)
    out = np.zeros(6)
    for k, axis in enumerate(SPATIAL_AXES):
        if prefix + axis in vector.axes:
            out[k] = vector[prefix + axis]
    return out


def displaced_pose(mech: Mechanism, cfg: Configuration, twist: LabelledVector, scale: float = 1.0) -> Pose:
    """The end-effector placement(s) moved by ``scale`` times the twist at the reference point(s)."""
    return Pose({ee: displaced(cfg.ee[ee], scale * ee_screw(mech, twist, ee), cfg.reference_point(ee))
                 for ee in mech.end_effectors}, cfg.pose_name)


def deflected_configurations(mech: Mechanism, cfg: Configuration, twist: LabelledVector, scale: float,
                             frames: int = 1) -> list[Configuration]:
    """The mechanism re-assembled at ``s * scale * dx`` for s = 1/frames, 2/frames, ..., 1.

    Each frame starts from the previous one; raises :class:`~pm2e_pin.errors.PoseError` when
    the joints cannot reach a displaced pose.
    """
    out, start = [], cfg
    for k in range(1, frames + 1):
        pose = displaced_pose(mech, cfg, twist, scale * k / frames)
        start = assemble(mech, pose, start=start, reference=cfg.reference_local)
        out.append(start)
    return out
