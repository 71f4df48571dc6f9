"""Cartesian stiffness and static wrench of any mechanism: a PM (Eq. 2.43) or a PM2E (Eq. 6.2).

The entry points of the stiffness stage: :func:`stiffness` and :func:`net_wrench` give a
model with one end-effector the PM analysis (:mod:`.pm`) and a model with two the PM2E
analysis (:mod:`.pm2e`).
"""
from __future__ import annotations

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..labelled import LabelledVector
from ..model.mechanism import Mechanism
from .pm import StiffnessResult, pm_net_wrench, pm_stiffness
from .pm2e import Pm2eStiffness, pm2e_stiffness, static_wrenches


def stiffness(mech: Mechanism, cfg: Configuration, loading: str = "thesis", moment_arm: str = "ee",
              structural: bool = True, torsion: str | None = None,
              frame: str = "ee") -> StiffnessResult | Pm2eStiffness:
    """Cartesian stiffness matrix K at ``cfg`` (Eq. 2.43; a PM2E: Eq. 6.2).

    Twists and wrenches are at the end-effector reference point, world axes. ``structural``
    selects the structural compliance of links and flexures (Eqs. 2.36-2.39; off: Eq. 3.18);
    ``torsion`` (``polar`` or ``saint-venant``) overrides the beams' torsion rule. Returns K,
    the net wrench of the chains and the two terms of Eq. 2.43, all labelled. A model with two
    end-effectors gets the PM2E analysis (:func:`pm2e_pin.statics.pm2e.pm2e_stiffness`).
    ``frame``: ``ee`` (the reference points, world axes), ``measurement`` (the model's
    measurement frames) or ``world`` (the points coinciding with the origin), Eq. 6.26.
    """
    if mech.is_pm2e:
        if moment_arm != "ee":
            raise StiffnessError(None, "moment arm", "the base-point moment arm is for single end-effector PMs")
        return pm2e_stiffness(mech, cfg, loading, structural, torsion, frame)
    return pm_stiffness(mech, cfg, loading, moment_arm, structural, torsion, frame)


def net_wrench(mech: Mechanism, cfg: Configuration) -> LabelledVector:
    """The net wrench the chains apply on the end-effector at its reference point (Eq. 2.20);
    for a PM2E the wrenches on both end-effectors at their reference points (Eq. 5.62)."""
    if mech.is_pm2e:
        return static_wrenches(mech, cfg, "ee")
    return pm_net_wrench(mech, cfg)
