"""K, the wrench and deflections of a reduced-mobility end-effector, on its declared directions.

An end-effector may declare the directions it has (``<pm2e:end_effector directions="x y">``,
``--ee-directions``): a Delta's platform only translates, a 5-bar's end-effector is a point
that moves in its plane. Its other directions are *constrained*: held rigidly by parts the
model does not draw (the Delta's parallelograms keep the platform's orientation), or not
coordinates of the end-effector at all (the rotation of a 5-bar's point body, which its point
closures leave undetermined). The analysis is done in full as for any mechanism (Eq. 2.43;
Eq. 6.2 for a PM2E) and restricted here, in one place.

Restricting. With P the n x d matrix whose columns are the declared axes (unit twists at the
reference point, world axes; for a PM2E each end-effector's own), the end-effector moves only
in span(P), dx = P dy, so the stiffness it shows and the wrench components that do work on
its motion are

    K_D = P^T K P,        W_D = P^T W                                   (the block of K)

and an applied wrench w acts through P^T w: dy = K_D^-1 P^T w. The other components of W and
of w are carried by the constraint (reported as such, never as zeros of K_D). The block, not the
compliance (P^T K^-1 P)^-1, is the physics here: the compliance form would let the constrained
directions move freely and unloaded, which is what a constraint forbids (the Delta's legs, drawn
as rods with ball ends, give its rotations a finite stiffness that the parallelograms override;
with the compliance form the platform would tilt instead of translating, and K_D would be
singular). Where the constrained directions are free and uncoupled, as the rotation of a 5-bar's
point body about the point of its closures (the legs' forces pass through the point, so K's rz
row and column vanish when the reference point is there), the two forms agree: K_D is then the
2x2 J^-T K_q J^-1 of the point, J the Jacobian from the actuated joints to the point's velocity.
A pure translation moves every point of the body alike, so with ``translations`` declared
K_D does not depend on where the reference point is.

A model without structural compliance whose chains constrain the end-effector (a 3-RPS drawn
with rigid links) has no K on all axes: its constrained directions are infinitely stiff. Its K
on the end-effector's freedoms is defined; :func:`on_freedoms` gives it where the freedoms lie
along axes (``pm2e stiffness`` uses it when structural compliance is asked for, the default).

The declared directions must be motions the mechanism permits (its mobility at the analysed
pose, :func:`pm2e_pin.kinematics.jacobians.mobility`): a direction outside it is an error that
names it (a 3-RPS platform cannot translate along x or y).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import ModelError
from ..kinematics.assembly import Configuration
from ..kinematics.jacobians import mobility
from ..labelled import SPATIAL_AXES, LabelledMatrix, LabelledVector, analysis_rows, axes_for
from ..model.mechanism import Mechanism

MOBILITY_TOL = 1e-7  # a declared unit twist farther than this from the permitted twists is not permitted


def declared_axes(mech: Mechanism) -> tuple[str, ...]:
    """The labels K is expressed on: every end-effector's declared axes (``e1.``/``e2.`` prefixed
    for a PM2E), or all of the analysis space for one that declares none."""
    several = len(mech.end_effectors) > 1
    out: list[str] = []
    for k, ee in enumerate(mech.end_effectors):
        prefix = f"e{k + 1}." if several else ""
        out += [prefix + a for a in mech.directions.get(ee, axes_for(mech.planar))]
    return tuple(out)


def restrict_matrix(mech: Mechanism, K: LabelledMatrix) -> LabelledMatrix:
    """P^T K P: the block of K on the declared axes (K itself where nothing is declared)."""
    keep = declared_axes(mech)
    return K if keep == tuple(K.rows) else block(K, keep)


def block(M: LabelledMatrix, keep: tuple[str, ...]) -> LabelledMatrix:
    """The block of a labelled matrix on the axes ``keep`` (rows and columns)."""
    idx = [M.rows.index(a) for a in keep]
    return LabelledMatrix(M.values[np.ix_(idx, idx)].copy(), keep, keep)


def split_vector(mech: Mechanism, v: LabelledVector) -> tuple[LabelledVector, LabelledVector]:
    """(P^T v, the components along the constrained axes) of a wrench on the full axes."""
    keep = declared_axes(mech)
    held = tuple(a for a in v.axes if a not in keep)
    return (LabelledVector(np.array([v[a] for a in keep]), keep),
            LabelledVector(np.array([v[a] for a in held]), held))


def permitted_axes(mech: Mechanism, cfg: Configuration, mob=None) -> dict[str, tuple[str, ...]]:
    """Per end-effector, the axes of the analysis space along which the chains let it move at
    ``cfg`` (the unit twist at its reference point, world axes, within their permitted twists)."""
    mob = mob or mobility(mech, cfg)
    rows = analysis_rows(mech.planar)
    dim = len(rows)
    B = mob.twists  # orthonormal, at the world origin, analysis rows, end-effectors batched in model order
    out = {}
    for k, name in enumerate(mech.end_effectors):
        r = cfg.reference_point(name)
        out[name] = []
        for axis in axes_for(mech.planar):
            t = np.zeros(6)
            t[SPATIAL_AXES.index(axis)] = 1.0
            t[3:] += np.cross(r, t[:3])  # the same twist at the world origin
            u = np.zeros(B.shape[0])
            u[k * dim:(k + 1) * dim] = t[rows]
            if np.linalg.norm(u - B @ (B.T @ u)) <= MOBILITY_TOL * np.linalg.norm(u):
                out[name].append(axis)
    return {name: tuple(axes) for name, axes in out.items()}


def check_directions(mech: Mechanism, cfg: Configuration) -> None:
    """Raise :class:`ModelError` naming the declared directions the mechanism cannot move its
    end-effector(s) along at ``cfg`` (outside the twists its chains permit, as a unit twist at
    the reference point with world axes)."""
    if not mech.directions:
        return
    mob = mobility(mech, cfg)
    permitted = permitted_axes(mech, cfg, mob)
    for name, ee in mech.end_effectors.items():
        if name not in mech.directions:
            continue
        missing = [axis for axis in mech.directions[name] if axis not in permitted[name]]
        if missing:
            where = cfg.label
            raise ModelError(mech.files, ee.where if ee.directions else "--ee-directions",
                             f"declares directions {' '.join(mech.directions[name])} but the mechanism cannot move "
                             f"end-effector '{name}' along {' '.join(missing)} at {where} (mobility {mob.dof}: "
                             f"{' '.join(missing)} missing)")


def rigid_constraints(mech: Mechanism) -> bool:
    """Whether some chain constrains the end-effector (fewer freedoms than the analysis space) and
    the model has no structural compliance at all: its constrained directions are then rigid."""
    dim = len(axes_for(mech.planar))
    return not mech.elements and any(c.connectivity < dim for c in mech.chains)


def on_freedoms(mech: Mechanism, cfg: Configuration) -> tuple[Mechanism, str]:
    """A mechanism whose chains hold their constrained directions rigidly (:func:`rigid_constraints`)
    as one whose end-effectors declare the directions they have at ``cfg``, and a note saying so.

    With infinite structural stiffness K is not defined on all axes (Sect. 2.4.2: it is infinite
    along the constrained directions); on the end-effector's freedoms it is, and it is the block of
    Eq. 3.18's K there (the constraint wrenches do no work on permitted twists). This is that
    block when the freedoms at ``cfg`` lie along axes of the analysis space (a 3-RPS platform at a
    symmetric pose: rx ry z); otherwise (or with directions already declared that need it) the
    answer is a :class:`StiffnessError` that says how to proceed."""
    from ..errors import StiffnessError
    note = ("no structural compliance in the model, so its chains hold their constrained directions rigidly "
            "(infinite stiffness, Sect. 2.4.2): K is given on the end-effector's freedoms at this pose")
    if mech.directions:
        return mech, f"{note}, its declared directions"
    mob = mobility(mech, cfg)
    permitted = permitted_axes(mech, cfg, mob)
    if sum(len(a) for a in permitted.values()) != mob.dof:
        raise StiffnessError(mech.files, cfg.label, f"no structural compliance in the model, so K is infinite along "
                             f"its constrained directions (Sect. 2.4.2), and its {mob.dof} freedom(s) at this pose "
                             "are not along axes of the analysis space: add structural elements, or analyse "
                             "without structural compliance (--no-structural: Eq. 3.18, zero stiffness in the "
                             "constrained directions)")
    shown = "; ".join(f"{ee}: {' '.join(axes)}" for ee, axes in permitted.items())
    return replace(mech, directions=dict(permitted)), (
        f"{note} ({shown}), as if declared with --ee-directions; --no-structural gives Eq. 3.18's K on all axes "
        "(zero stiffness in the constrained directions)")


@dataclass(frozen=True)
class RestrictedStiffness:
    """A stiffness result on the declared directions: K_D = P^T K P, W_D = P^T W (module docstring).

    ``full`` is the analysis on all axes; ``constrained`` the axes that are not directions of the
    end-effector(s), held by their constraint, and ``constraint_wrench`` the components of the
    chains' wrench along them, which that constraint carries. Every other attribute of the full
    result (``loading``, ``configuration``, ``frame``, ...) is the full result's.
    """

    full: object  # StiffnessResult
    K: LabelledMatrix
    wrench: LabelledVector
    constraint_wrench: LabelledVector

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows

    @property
    def constrained(self) -> tuple[str, ...]:
        return self.constraint_wrench.axes

    @property
    def elastic_part(self) -> LabelledMatrix:
        return block(self.full.elastic_part, self.K.rows)

    @property
    def loading_part(self) -> LabelledMatrix:
        return block(self.full.loading_part, self.K.rows)

    def __getattr__(self, name):  # the rest of the full result, e.g. loading, configuration, frame
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.full, name)


def with_note(result, note: str):
    """``result`` (a stiffness result, full or restricted) with one more note."""
    if isinstance(result, RestrictedStiffness):
        return replace(result, full=with_note(result.full, note))
    return replace(result, notes=tuple(result.notes) + (note,))


def restrict(mech: Mechanism, cfg: Configuration, result):
    """``result`` on the declared directions of the end-effector(s) (unchanged where none declares
    any), after checking that the mechanism permits them at ``cfg``."""
    if not mech.directions:
        return result
    check_directions(mech, cfg)
    wrench, held = split_vector(mech, result.wrench)
    return RestrictedStiffness(result, restrict_matrix(mech, result.K), wrench, held)


def constrained_text(mech: Mechanism, result) -> list[str]:
    """Lines that say which directions are constrained and what the constraint carries."""
    if not isinstance(result, RestrictedStiffness):
        return []
    declared = "; ".join(f"{ee}: {' '.join(axes)}" for ee, axes in mech.directions.items())
    return [f"declared end-effector directions: {declared}; constrained (held, not in K): "
            f"{' '.join(result.constrained)}",
            result.constraint_wrench.to_text("wrench the end-effector's constraint carries (along the constrained "
                                             "directions):")]
