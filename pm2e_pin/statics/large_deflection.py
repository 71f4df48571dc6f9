"""Large deflections: where a load takes the mechanism, solved in increments (``pm2e deflect``).

The mechanism starts at a pose with its springs as they are, held there by whatever wrench its
chains' wrench needs (none where the pose is an equilibrium); that holding wrench stays, as a
dead load on each end-effector's reference point, and the loads are added to it in N equal
increments. Each increment is solved to the equilibrium of the elastic model (:mod:`.elastic`)
with the end-effectors free, by Newton's method whose Jacobian is the tangent stiffness
(:mod:`.equilibrium`), from the previous increment's equilibrium. As the load goes to zero the
displacement tends to dx = K^-1 w of the tangent K at the pose, to second order in w.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from ..errors import ModelError, StiffnessError
from ..kinematics.assembly import Configuration, attached, detached, with_kinematics
from ..labelled import LabelledVector, analysis_rows, ee_axes
from ..model.mechanism import Mechanism
from .deflection import length_scaling
from .elastic import elastic_model, rest_array, rest_values, rigid_states
from .equilibrium import RigidChainError
from .loads import NO_LOADS, Loads, check_loads
from .newton import equilibrium
from .options import AnalysisOptions, options_or_keywords
from .result import StiffnessResult
from .subspace import restrict, restrict_matrix, split_vector
from .tangent import equilibrium_configuration, state_configuration, tangent_result

DEFAULT_STEPS = 10
MAX_HALVINGS = 5  # an increment Newton cannot solve is retried in up to 32 sub-steps
MAX_STEPS = 10_000  # increments a deflection may be asked for
STABILITY_TOL = 1e-9  # a negative eigenvalue of K's symmetric part above this (relative) is instability


@dataclass(frozen=True)
class Increment:
    fraction: float  # of the loads applied
    iterations: int  # Newton steps, over its sub-steps
    residual: float
    substeps: int = 1  # > 1 where the increment had to be cut to converge


@dataclass(frozen=True)
class LargeDeflection:
    """The deflected equilibrium and the way there."""

    start: Configuration  # the pose the loads were applied at
    configuration: Configuration  # the deflected equilibrium (joint values, end-effector placements)
    displacement: LabelledVector  # each end-effector's finite twist from the start, at its reference point (rad, m)
    stiffness: StiffnessResult  # the tangent K (exact) at the deflected equilibrium, on the declared directions
    holding: dict  # end-effector -> the holding wrench (6, at its reference point, world axes)
    loads: Loads
    increments: tuple  # Increment per step
    deformation: dict  # element name -> delta (6, its frame) at the deflected equilibrium
    path: tuple = ()  # the equilibrium configuration after each increment (joint values, EE placements; no Data)

    def __post_init__(self):  # a result keeps no per-pose Pinocchio Data (with_kinematics gives it again)
        object.__setattr__(self, "start", detached(self.start))
        object.__setattr__(self, "configuration", detached(self.configuration))

    @property
    def residual(self) -> float:
        """The last equilibrium's residual (relative)."""
        return self.increments[-1].residual


def holding_wrenches(mech: Mechanism, eq, cfg: Configuration) -> dict:
    """What holds each end-effector at the solved held equilibrium ``eq`` (of ``cfg``): minus the
    chains' wrench (and the end-effector's weight), as a wrench at its reference point, world axes (6,
    thesis order): the balance of the end-effector body (Eqs. 2.20, 5.62) with the wrench shifted by
    m' = m - r x f."""
    rows = list(eq.model.rows)
    W0 = eq.wrenches()[0]
    out, m = {}, len(rows)
    for i, name in enumerate(mech.end_effectors):
        w = np.zeros(6)
        w[rows] = -W0[i * m:(i + 1) * m]
        r = cfg.reference_point(name)
        w[:3] -= np.cross(r, w[3:])  # the moment about the reference point
        out[name] = w
    return out


def finite_twist(a: pin.SE3, b: pin.SE3, ref_a: np.ndarray, ref_b: np.ndarray) -> np.ndarray:
    """The twist [phi; dp] taking placement ``a`` to ``b`` in the chart of
    :func:`pm2e_pin.model.poses.displaced`: rotation exp(phi) about the reference point, which moves by dp
    (phi = log(R_b R_a^T), the rotation vector; to first order the twist x of K = -dW/dx, Eq. 2.23)."""
    return np.concatenate((pin.log3(b.rotation @ a.rotation.T), ref_b - ref_a))


def joints_outside_limits(mech: Mechanism, cfg: Configuration) -> list[str]:
    """Each chain joint whose value at ``cfg`` lies outside its URDF limits, in words."""
    model, out = mech.model, []
    for c in mech.chains:
        for j in c.joints:
            v, lo, hi = cfg.q[j.idx_q], model.lowerPositionLimit[j.idx_q], model.upperPositionLimit[j.idx_q]
            if not lo <= v <= hi:
                unit = "m" if j.kind == "prismatic" else "rad"
                out.append(f"joint '{j.name}' at {v:.6g} {unit}, outside its limits [{lo:.6g}, {hi:.6g}]")
    return out


def _increment(mech, em, cfg, state, rest, applied, s0: float, s1: float, where: str):
    """Solve the equilibrium at load fraction ``s1`` from the one at ``s0``; where Newton fails or a
    joint passes its limits, halve the step (down to 1/2^MAX_HALVINGS of it) before giving up.
    Returns the state, the Newton steps taken, the last residual and the sub-steps used."""
    parts, iterations, done = 1, 0, 0
    start = state
    while done < parts:
        s = s0 + (s1 - s0) * (done + 1) / parts
        try:
            sol = equilibrium(em, state, rest, applied(s), cfg.reference_local, free_ees=True, what="the equilibrium")
            outside = joints_outside_limits(mech, equilibrium_configuration(mech, sol, cfg))
            problem = None if not outside else ("the equilibrium puts " + "; ".join(outside) + ": the load takes the "
                                                "mechanism past its joint limits (give a smaller load)")
        except StiffnessError as exc:
            sol, problem = None, (f"{exc.problem}; the load may pass a limit point (buckling, a singular pose) or "
                                  "need a smaller load")
        if problem is None:
            state, iterations, done = sol.state, iterations + int(sol.solution.iterations[0]), done + 1
            continue
        if parts >= 2 ** MAX_HALVINGS:
            halved = f" (also in {parts} sub-steps)" if parts > 1 else ""
            raise StiffnessError(mech.files, where, problem + halved)
        parts, done, state = 2 * parts, 0, start  # the increment again, in twice as many steps
    return state, iterations, float(sol.solution.residual[0]), parts


def deflect(mech: Mechanism, cfg: Configuration, loads: Loads | AnalysisOptions, steps: int = DEFAULT_STEPS,
            **keywords) -> LargeDeflection:
    """Apply ``loads`` at ``cfg`` in ``steps`` increments (see the module docstring).

    ``loads``: a :class:`~pm2e_pin.statics.loads.Loads`, with the elastic model's options as
    keywords (``structural=False``, ``torsion=...``); or an
    :class:`~pm2e_pin.statics.options.AnalysisOptions` with the loads in it. The elastic model is
    that of its structural compliance and torsion rule; K at the deflected equilibrium is
    ``exact``'s at the reference points (a frame or moment arm other than ``ee`` is refused).

    Where the equilibrium reached is unstable although the start was stable (load control jumped
    a limit point onto a saddle), the load is applied again in 4 and 16 times as many increments;
    if it still is, :class:`StiffnessError`. An unstable start (a preload the holding wrench keeps
    in place, the 6-UPS at GD) is said in a note."""
    if isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or not 1 <= steps <= MAX_STEPS:
        raise StiffnessError(None, "--steps", f"{steps!r} is not a whole number of increments from 1 to {MAX_STEPS}")
    steps = int(steps)
    options = (options_or_keywords(loads, **keywords) if isinstance(loads, AnalysisOptions) else
               options_or_keywords(None, loads=loads, **keywords))
    if options.frame != "ee" or options.moment_arm != "ee":
        raise StiffnessError(None, "deflect", "the displacement and K are taken at the reference points (frame and "
                             "moment arm ee)")
    loads = options.loads
    check_loads(mech, loads)
    cfg = attached(mech, cfg)
    em = elastic_model(mech, options)
    rest = rest_array(em, [rest_values(mech, cfg)])
    start = rigid_states(em, [cfg])
    try:
        eq0 = equilibrium(em, start, rest, NO_LOADS, cfg.reference_local)
    except RigidChainError:  # a rigid lower-mobility chain: the pose is taken as it is, held by nothing
        eq0 = None
    if eq0 is not None:
        hold = holding_wrenches(mech, eq0, cfg)
        state = eq0.state
    else:
        hold, state = {name: np.zeros(6) for name in mech.end_effectors}, start
    notes = []
    if eq0 is not None and _negative_curvature(mech, tangent_result(mech, eq0, cfg)) is not None:
        notes.append("the start pose is an unstable equilibrium under the wrench that holds it (the symmetric part "
                     "of K there has a negative eigenvalue): the deflection follows one branch of it")

    def applied(s: float) -> Loads:  # the holding wrench and the fraction s of the loads
        return Loads({name: hold[name] + s * np.asarray(loads.wrenches.get(name, np.zeros(6)), dtype=float)
                      for name in mech.end_effectors},
                     None if loads.gravity is None else s * np.asarray(loads.gravity, dtype=float),
                     {j: s * v for j, v in loads.torques.items()})

    for count in sorted({min(k * steps, MAX_STEPS) for k in (1, 4, 16)}):
        end, K, increments, path = _follow(mech, em, cfg, state, rest, applied, count)
        curvature = _negative_curvature(mech, K)
        if curvature is None or notes:
            break
    if curvature is not None and not notes:
        raise StiffnessError(mech.files, "the deflected equilibrium", f"the equilibrium reached is unstable (the "
                             f"symmetric part of K has the eigenvalue {curvature:.3g}, lengths scaled by the "
                             f"mechanism's size), also in {count} increments: the load passes a limit point "
                             "(snap-through, buckling) that load control cannot follow")
    if count != steps:
        notes.append(f"in {steps} increments the equilibrium reached was unstable (a limit point jumped); the load "
                     f"was applied again in {count}")
    if curvature is not None:
        notes.append(f"the deflected equilibrium is unstable too (the symmetric part of K has the eigenvalue "
                     f"{curvature:.3g}, lengths scaled by the mechanism's size)")
    rows = analysis_rows(mech.planar)
    end_cfg = K.configuration
    disp = np.concatenate([finite_twist(cfg.ee[e], end_cfg.ee[e], cfg.reference_point(e),
                                        end_cfg.reference_point(e))[list(rows)] for e in mech.end_effectors])
    deformation = K.equilibrium.deformations() if K.equilibrium is not None else {}
    axes = ee_axes(mech.planar, len(mech.end_effectors))
    deflected = with_kinematics(mech, replace(end_cfg, pose_name=None))
    displacement, _ = split_vector(mech, LabelledVector(disp, axes))  # on the declared directions, if any
    K = replace(K, notes=tuple(K.notes) + tuple(notes))
    try:
        restricted = restrict(mech, deflected, K)
    except ModelError as exc:
        raise StiffnessError(mech.files, "the deflected equilibrium", f"{exc.problem}: the load takes the "
                             "mechanism to a singular pose") from None
    return LargeDeflection(cfg, deflected, displacement, restricted, hold, loads, tuple(increments), deformation,
                           tuple(path))


def _follow(mech, em, cfg, state, rest, applied, steps: int):
    """The load in ``steps`` increments from ``state``: the end state, K there, the increments, the path."""
    increments, path = [], []
    for k in range(1, steps + 1):
        state, iterations, residual, tries = _increment(mech, em, cfg, state, rest, applied, (k - 1) / steps,
                                                        k / steps, f"increment {k} of {steps}")
        increments.append(Increment(k / steps, iterations, residual, tries))
        path.append(state_configuration(mech, em, state, replace(cfg, pose_name=None), kinematics=False))
    final = replace(applied(1.0), wrenches={})
    try:
        eq = equilibrium(em, state, rest, final, cfg.reference_local)
        K = tangent_result(mech, eq, replace(cfg, pose_name=None), "ee", final,
                           (f"at the equilibrium under the load, reached in {steps} increments",))
    except StiffnessError as exc:
        raise StiffnessError(mech.files, "the deflected equilibrium", exc.problem) from None
    return state, K, increments, path


def _negative_curvature(mech: Mechanism, result) -> float | None:
    """The most negative eigenvalue of K's symmetric part (on the declared directions, translations
    scaled by the mechanism's size), or None where it is positive semi-definite to round-off. For a
    conservative system that symmetric part is the Hessian of the potential (docs/loading-term.md,
    the symmetry law), so a negative eigenvalue is an unstable equilibrium."""
    K = restrict_matrix(mech, result.K)
    S = length_scaling(mech, K.rows, result.configuration.q)
    Ks = S @ K.values @ S
    w = np.linalg.eigvalsh((Ks + Ks.T) / 2)
    return float(w[0]) if w[0] < -STABILITY_TOL * max(abs(w[-1]), abs(w[0])) else None
