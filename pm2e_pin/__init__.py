"""pm2e-pin: Cartesian stiffness of parallel manipulators (and PM2Es) with Pinocchio.

    import pm2e_pin as pm
    mech = pm.load_mechanism("models/mechanism_I.urdf")
    cfg = pm.assemble(mech, "I-a")
    K = pm.stiffness(mech, cfg, loading="thesis").K      # labelled 3x3, rz x y
"""
__version__ = "0.1.0"

from .assembly import Configuration, assemble  # noqa: E402
from .errors import ModelError, Pm2eError, PoseError, SingularityError, StiffnessError  # noqa: E402
from .finite_difference import stiffness_fd  # noqa: E402
from .mechanism import Mechanism, load_mechanism  # noqa: E402
from .poses import Pose, named_pose  # noqa: E402
from .cartesian_stiffness import StiffnessResult, stiffness  # noqa: E402
from . import cli  # noqa: E402,F401

__all__ = ["Configuration", "Mechanism", "ModelError", "Pm2eError", "Pose", "PoseError", "SingularityError",
           "StiffnessError", "StiffnessResult", "assemble", "load_mechanism", "named_pose", "stiffness",
           "stiffness_fd"]
