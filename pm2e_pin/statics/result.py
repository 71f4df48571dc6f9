"""What a stiffness analysis returns, for any mechanism and any loading variant."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..kinematics.assembly import Configuration, detached
from ..labelled import LabelledMatrix, LabelledVector


@dataclass(frozen=True)
class StiffnessResult:
    """K and what it was computed from, labelled (``rx ... z``, a PM2E ``e1.* e2.*``), in ``frame``.

    ``K = loading_part + elastic_part``: the elastic part is Eq. 2.59 (``thesis``, ``none``) or the
    tangent of the elastic model without its load terms (``exact``). ``wrench`` is what the
    mechanism's chains apply on the end-effector(s) (Eqs. 2.20, 5.62); ``joint_torques`` every
    joint's torque (N m or N) in the state K refers to; ``configuration`` that state.
    """

    K: LabelledMatrix
    wrench: LabelledVector
    elastic_part: LabelledMatrix
    loading_part: LabelledMatrix
    loading: str
    moment_arm: str
    configuration: Configuration
    chain_wrenches: dict = field(default_factory=dict)  # leg name -> LabelledVector (at the reference point)
    structural: bool = True
    torsion: str | None = None
    frame: str = "ee"
    joint_torques: dict = field(default_factory=dict)  # joint name -> torque
    loads: object = None  # pm2e_pin.statics.loads.Loads, or None
    notes: tuple = ()  # what the variant assumed here, in words (printed with the result)
    equilibrium: object = None  # the elastic model's equilibrium (exact: pm2e_pin.statics.newton.Equilibrium), or None
    hold: str | None = None  # with loads: who holds the pose ("actuators" or "fixture")

    def __post_init__(self):  # a result keeps no per-pose Pinocchio Data (with_kinematics gives it again)
        object.__setattr__(self, "configuration", detached(self.configuration))

    @property
    def axes(self) -> tuple[str, ...]:
        return self.K.rows
