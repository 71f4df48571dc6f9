"""Joint limits at an equilibrium of the elastic model.

The elastic model does not enforce the joints' limits (a limit is a unilateral contact, outside
the thesis's smooth model): a joint that the equilibrium takes past its limit is said by name, with
how far, since the real mechanism would rest on the limit there (the 2F-85's couplers, pushed by its
spring links); analysed with the joint locked (``--lock``), a joint that rests on its limit is said
with its lock's reaction and whether the limit alone, which can only push away from itself, would
hold it there.
"""
from __future__ import annotations

import numpy as np

from ..model.mechanism import Mechanism

#: a joint this close to its limit (relative to the limit, at least 1 rad or 1 m) rests on it
AT_LIMIT = 1e-9


def limit_notes(mech: Mechanism, eq, n: int = 0) -> tuple:
    """The notes on the joints past or (locked) on their limits at pose ``n`` of the equilibrium ``eq``
    (:class:`~pm2e_pin.statics.newton.Equilibrium`)."""
    q = eq.state.q[n]
    torques = None
    out = []
    for j in mech.joints:
        unit, torque_unit = ("rad", "N m") if j.kind == "revolute" else ("m", "N")
        for bound, side, inward in (*zip(mech.limits(j.joint_id), ("lower", "upper"), (1.0, -1.0)),):
            if not np.isfinite(bound) or abs(bound) > 1e6:
                continue
            past = inward * (bound - float(q[j.idx_q]))  # > 0: beyond the limit
            tol = AT_LIMIT * max(1.0, abs(bound))
            if past > tol:
                out.append(f"joint '{j.name}' is past its {side} limit {bound:.6g} {unit} by {past:.3g} {unit} at the "
                           "equilibrium (limits are not part of the elastic model: the real joint would rest on it; "
                           f"--lock {j.name} analyses it resting there)")
            elif past >= -tol and j.name in eq.model.locked:
                torques = eq.joint_torques()[n] if torques is None else torques
                r = torques[j.name]  # what the lock supplies
                holds = inward * r >= 0  # a lower limit pushes up, an upper one down
                out.append(f"joint '{j.name}' (locked) rests on its {side} limit {bound:.6g} {unit}, the lock's "
                           f"reaction {r:.3g} {torque_unit}: " + ("the limit alone would hold it there" if holds else
                                                        "the limit alone would not hold it (it would leave the limit)"))
    return tuple(out)
