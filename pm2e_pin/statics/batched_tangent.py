"""``exact`` at many assembled poses at once: the N-pose case of :func:`.tangent.elastic_stiffness`.

The elastic equilibrium of every pose, the end-effectors held where the poses put them, is one
batched Newton solve (:func:`.newton.equilibrium`: a pose that has converged waits for the others),
and K_O = Y A^-1 B - Z of every pose one batched condensation (:meth:`.newton.Equilibrium.stiffness`);
each pose's K is then mapped to the analysis frame with the moment-arm term of its body-fixed
reference points, as :func:`.tangent.tangent_result` maps one pose's. A map (:mod:`pm2e_pin.studies.maps`)
uses it for ``exact`` without loads.

Where the batch cannot stand for its poses one by one, every pose of it is handed back (``ok``
False) and the map analyses them through the single-pose API instead:

- the batched solve fails (a pose does not converge, or is singular): the others are not told apart;
- the mechanism has an idle freedom (a rod spinning between balls) or redundant closure equations:
  which joint holds the freedom, and which equations repeat the others, are judged per pose by the
  single-pose route, and a batch would take the first pose's judgement for all.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from ..errors import StiffnessError
from ..kinematics.assembly import Configuration
from ..model.mechanism import Mechanism
from .batched import BatchedStiffness, check_batch_covers
from .elastic import elastic_model, rest_array, rest_values, rigid_states
from .frames import frame_adjoint, frame_points, moment_arm_term
from .newton import equilibrium
from .options import DEFAULT_OPTIONS, AnalysisOptions


class BatchedTangent:
    """``exact`` K and wrench of N assembled poses (module docstring), for one mechanism and options."""

    #: poses solved together: the Newton system is N x size x size (Mechanism IV: 128 poses, about 20 MB)
    batch = 128

    def __init__(self, mech: Mechanism, options: AnalysisOptions = DEFAULT_OPTIONS):
        """The batched ``exact`` analysis of ``options`` (:class:`~pm2e_pin.statics.options.AnalysisOptions`:
        its structural compliance, torsion rule and frame; without loads: :func:`.batched.check_batch_covers`)."""
        check_batch_covers(mech, options.loads)
        self.mech, self.frame = mech, options.frame
        self.em = elastic_model(mech, options)

    def __call__(self, q: np.ndarray, ees: dict, reference_local: dict) -> BatchedStiffness:
        """K and the wrench at the poses with joint values ``q`` (N x nq); ``ees``: end-effector name ->
        (R, p) of each pose (where the poses hold them); ``reference_local``: the reference points in
        the end-effector frames."""
        mech, N = self.mech, len(q)
        cfgs = [Configuration(q[n], {name: pin.SE3(R[n], p[n]) for name, (R, p) in ees.items()}, reference_local,
                              0.0, 0.0) for n in range(N)]
        dim = len(mech.end_effectors) * (3 if mech.planar else 6)
        K, W = np.full((N, dim, dim), np.nan), np.full((N, dim), np.nan)
        none = BatchedStiffness(K, W, np.zeros(N, dtype=bool), ())
        try:
            eq = equilibrium(self.em, rigid_states(self.em, cfgs), rest_array(self.em, [rest_values(mech, c)
                                                                                           for c in cfgs]),
                             reference_local=reference_local)
            if eq.idle or eq.problem.dropped:  # judged per pose by the single-pose route
                return none
            K0, W0 = eq.stiffness(elastic_part=False)[0], eq.wrenches()
        except StiffnessError:
            return none
        placements = eq.placements()
        for n, cfg in enumerate(cfgs):  # Eq. 6.26 and the moment-arm term, as tangent_result
            held = replace(cfg, ee={name: pin.SE3(M) for name, M in zip(self.em.ee_nodes, placements[n])})
            frames = frame_points(mech, held, self.frame)
            Ad = frame_adjoint(mech, frames)
            K[n] = Ad.T @ K0[n] @ Ad + moment_arm_term(mech, frames, W0[n])
            W[n] = Ad.T @ W0[n]
        ok = np.isfinite(K).all(axis=(1, 2)) & np.isfinite(W).all(axis=1)
        return BatchedStiffness(K, W, ok, ())
