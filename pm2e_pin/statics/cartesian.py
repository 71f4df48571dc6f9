"""Cartesian stiffness and static wrench of any mechanism: a PM (Eq. 2.43) or a PM2E (Eq. 6.2).

The entry points of the stiffness stage. ``thesis`` and ``none`` come from the Jacobian of the
mechanism's graph (:func:`pm2e_pin.statics.pm2e.graph_stiffness`; a PM is the graph with one
end-effector), ``exact`` from the elastic model (:func:`pm2e_pin.statics.tangent.elastic_stiffness`).
With loads, the mechanism holds the pose itself (:func:`pm2e_pin.statics.tangent.loaded_equilibrium`)
and every variant is taken in that equilibrium.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration, attached
from ..labelled import LabelledVector
from ..model.mechanism import Mechanism
from .equilibrium import RigidChainError
from .loads import check_loads
from .options import AnalysisOptions, options_or_keywords
from .pm2e import graph_stiffness, static_wrenches
from .redundant import is_redundant_arm, redundant_net_wrench, redundant_stiffness
from .result import StiffnessResult
from .subspace import restrict
from .tangent import (
    elastic_stiffness,
    equilibrium_configuration,
    held_equilibrium,
    holding_notes,
    loaded_equilibrium,
)

RIGID_EXACT_NOTE = ("exact without structural compliance: the constrained directions neither deform nor carry load "
                    "(Eq. 3.18's model), so their twists of restriction enter the loading term; turn structural "
                    "compliance on for the elastic model")


def check_finite(mech: Mechanism, result: StiffnessResult) -> StiffnessResult:
    """``result`` unchanged if its K and wrench are finite; otherwise a :class:`StiffnessError`
    naming the entry and the stiffest joint: numbers that overflow (a stiffness of 1e308, a unit
    slip) are refused, never returned as inf or NaN."""
    for what, m in (("K", result.K.values), ("the wrench", result.wrench.values),
                    ("K's elastic part", result.elastic_part.values)):
        bad = np.argwhere(~np.isfinite(m))
        if len(bad) == 0:
            continue
        axes = result.K.rows
        entry = (f"{what}[{','.join(axes[i] for i in bad[0])}]" if m.ndim == 2 else f"{what}[{axes[bad[0][0]]}]")
        raise StiffnessError(mech.files, result.configuration.label, f"{entry} is {m[tuple(bad[0])]}: the "
                             f"computation overflows the floating-point range{stiffest_hint(mech)}")
    return result


def stiffest_hint(mech: Mechanism) -> str:
    """``; the stiffest joint is ...``: where an overflow most likely comes from."""
    joints = [j for c in mech.chains for j in c.joints if j.role.stiffness is not None]
    stiffest = max(joints, key=lambda j: j.role.stiffness, default=None)
    if stiffest is None:
        return ""
    unit = "N m/rad" if stiffest.kind == "revolute" else "N/m"
    return f"; the stiffest joint is '{stiffest.name}' at {stiffest.role.stiffness:g} {unit} ({stiffest.role.where})"


def stiffness(mech: Mechanism, cfg: Configuration, options: AnalysisOptions | str | None = None,
              **keywords) -> StiffnessResult:
    """Cartesian stiffness matrix K at ``cfg`` (Eq. 2.43; a PM2E: Eq. 6.2), see :func:`analyse`.

    ``options``: an :class:`~pm2e_pin.statics.options.AnalysisOptions`; or, as a shorthand, its
    options as keywords (``loading="exact", loads=...``) and the loading as a string
    (``stiffness(mech, cfg, "exact")``); not both. A result that overflows is refused
    (:func:`check_finite`); an end-effector that declares its directions gets K, the wrench and the
    parts on them (:mod:`.subspace`, the block P^T K P)."""
    options = options_or_keywords(options, **keywords)
    with np.errstate(over="ignore", invalid="ignore"):
        result = check_finite(mech, analyse(mech, cfg, options))
    return restrict(mech, cfg, result)


def analyse(mech: Mechanism, cfg: Configuration, options: AnalysisOptions) -> StiffnessResult:
    """Cartesian stiffness matrix K at ``cfg`` (Eq. 2.43; a PM2E: Eq. 6.2) with ``options``
    (:class:`~pm2e_pin.statics.options.AnalysisOptions`).

    Twists and wrenches are at the end-effector reference point(s), world axes (``frame``: ``ee``,
    ``measurement`` or ``world``, Eq. 6.26). ``structural`` selects the structural compliance of
    links and flexures (Eqs. 2.36-2.39; off: Eq. 3.18); ``torsion`` (``polar`` or
    ``saint-venant``) overrides the beams' torsion rule. ``loads``
    (:class:`~pm2e_pin.statics.loads.Loads`) act on the mechanism; ``hold``: ``actuators``, its
    actuated joints hold the pose (servos: their torques are what statics demands, and the
    end-effectors settle where the structure lets them), or ``fixture``, the end-effectors are
    clamped at the pose and the loads on the links are carried to the clamp. Returns K, the wrench
    of the chains and the two parts of K, all labelled. A redundant serial arm gets the compliance
    route for ``thesis`` and ``none`` (:mod:`.redundant`; the elastic model covers it for ``exact``).
    """
    loading, moment_arm, structural, loads, hold = (options.loading, options.moment_arm, options.structural,
                                                    options.loads, options.hold)
    cfg = attached(mech, cfg)
    check_loads(mech, loads)
    if not mech.has_legs:
        return _without_legs(mech, cfg, options)
    if not loads:
        if loading == "exact":
            try:
                return elastic_stiffness(mech, cfg, options)
            except RigidChainError:
                if structural:
                    raise
            return _with(graph_stiffness(mech, cfg, options), None, (RIGID_EXACT_NOTE,))
        if is_redundant_arm(mech):
            if options.frame != "ee":  # the compliance route gives K at the reference point only
                raise StiffnessError(mech.files, "frame", f"the {loading} variant of a redundant arm gives K at the "
                                     f"end-effector's reference point (frame ee), not in the {options.frame} frame: "
                                     "use loading exact (the elastic model) for that frame")
            return redundant_stiffness(mech, cfg, options)
        return graph_stiffness(mech, cfg, options)
    if moment_arm != "ee":
        raise StiffnessError(None, "moment arm", "the base-point moment arm takes no loads")
    if hold == "actuators":
        eq, rest = loaded_equilibrium(mech, cfg, options)
        at, notes = equilibrium_configuration(mech, eq, cfg), holding_notes(mech, cfg, eq, loading)
    else:
        eq = held_equilibrium(mech, cfg, options)
        at, rest, notes = cfg, None, ("the end-effectors are clamped at the pose: the loads on the links go to "
                                      "the clamp, which also takes the wrenches on the end-effectors",)
    if loading == "exact":
        try:
            return replace(elastic_stiffness(mech, at, options, rest, notes), hold=hold)
        except RigidChainError:
            if structural:
                raise
        if hold == "actuators":  # the rigid legs' K is taken at the pose, as thesis's
            notes = holding_notes(mech, cfg, eq, "exact with rigid legs")
        notes += (RIGID_EXACT_NOTE,)
    if is_redundant_arm(mech):
        raise StiffnessError(mech.files, "loads", f"the {loading} variant of a redundant arm takes no loads: use "
                             "loading exact (the elastic model)")
    result = graph_stiffness(mech, cfg, options, wrenches=eq.closure_wrenches(), gravity=loads.gravity)
    # every joint's torque is the statics of the equilibrium (the legs' weights included)
    return replace(_with(result, loads, notes), hold=hold, joint_torques=eq.joint_torques()[0])


def _without_legs(mech: Mechanism, cfg: Configuration, options: AnalysisOptions) -> StiffnessResult:
    """A mechanism that is no set of legs (closures between moving links, joints in several loops):
    the elastic model, ``exact`` or its elastic part (``none``); the analyses of legs by name."""
    loading, loads, hold = options.loading, options.loads, options.hold
    if loading == "thesis":
        mech.require_legs("loading thesis")
    if options.moment_arm != "ee":
        mech.require_legs("the base-point moment arm")
    rest, notes = None, ()
    if loads and hold == "actuators":
        eq, rest = loaded_equilibrium(mech, cfg, options)
        cfg, notes = equilibrium_configuration(mech, eq, cfg), holding_notes(mech, cfg, eq, loading)
    elif loads:
        notes = ("the end-effectors are clamped at the pose: the loads on the links go to the clamp, which also "
                 "takes the wrenches on the end-effectors",)
    result = elastic_stiffness(mech, cfg, options, rest, notes)
    if loading == "none":
        zero = replace(result.K, values=np.zeros_like(result.K.values))
        result = replace(result, K=result.elastic_part, loading_part=zero, loading="none")
    return replace(result, hold=hold if loads else None)


def _with(result: StiffnessResult, loads, notes: tuple) -> StiffnessResult:
    return replace(result, loads=loads if loads else None, notes=tuple(result.notes) + tuple(notes))


def net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20);
    for a PM2E the wrenches on both end-effectors at their reference points (Eq. 5.62)."""
    cfg = attached(mech, cfg)
    return redundant_net_wrench(mech, cfg) if is_redundant_arm(mech) else static_wrenches(mech, cfg, "ee")
