"""What the commands share: reading the model, the pose options, the lines that say where a
matrix is, and the names of the loading variants."""
from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError, PoseError
from ..labelled import LabelledVector  # noqa: F401 - re-exported for the commands
from ..model.file_format import JointRole
from ..model.mechanism import Mechanism, load_mechanism
from ..model.poses import Pose, named_pose, parse_pose_text, pose_text
from ..statics.frames import FRAMES, frame_points

LOADING_HELP = {
    "thesis": "Jacobian-derivative term as in the thesis (attachment vectors a_i held constant)",
    "exact": "consistent derivative (reference point fixed on the EE body; equals finite differences)",
    "none": "no loading term, J_e^-T K_qe J_e^-1 (Eq. 2.59)",
}


def parse_joint_stiffness(text: str) -> dict[str, JointRole]:
    """``NAME=K[@REST],...`` (``*`` for every chain joint without a role) -> actuated roles."""
    roles = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}' is not NAME=K or NAME=K@REST")
        name, value = item.split("=", 1)
        k_text, _, rest_text = value.partition("@")
        try:
            k = float(k_text)
            rest = float(rest_text) if rest_text else None
        except ValueError:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be numbers") from None
        if not k > 0:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness must be positive")
        roles[name.strip()] = JointRole(name.strip(), "actuated", k, rest, None, "--joint-stiffness")
    return roles


def load_model(args) -> Mechanism:
    overrides = parse_joint_stiffness(args.joint_stiffness) if getattr(args, "joint_stiffness", None) else None
    return load_mechanism(args.model, extension=args.extension, joint_stiffness=overrides,
                          end_effector_link=args.ee_link)


def parse_joint_values(mech: Mechanism, text: str) -> dict[str, float]:
    values = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = item.partition("=")
        if not sep:
            raise PoseError(None, "--joints", f"'{item}' is not NAME=VALUE")
        if not mech.model.existJointName(name.strip()):
            raise PoseError(mech.files, "--joints", f"unknown joint '{name.strip()}'")
        try:
            values[name.strip()] = float(value)
        except ValueError:
            raise PoseError(None, "--joints", f"'{value}' is not a number") from None
    return values


def pose_from_args(mech: Mechanism, args, option: str = "pose") -> Pose:
    """The pose of the command line: a name, or explicit EE placements (--ee, or --ee1 and --ee2
    for a PM2E) and joint values."""
    name = getattr(args, option)
    explicit = {k: getattr(args, k, None) for k in ("ee", "ee1", "ee2", "joints")}
    if name and option == "pose" and any(explicit.values()):
        raise PoseError(None, "--pose", "give a pose name, or an explicit --ee / --ee1 --ee2 / --joints pose, "
                        "not both")
    if name:
        return named_pose(mech, name)
    if any(explicit.values()):
        return Pose(explicit_ee(mech, explicit), None,
                    parse_joint_values(mech, explicit["joints"]) if explicit["joints"] else {})
    if mech.home_pose is None:
        raise PoseError(mech.files, None, "no pose given (--pose NAME or --ee ...) and the model has no named pose")
    return named_pose(mech, mech.home_pose)


def explicit_ee(mech: Mechanism, explicit: dict) -> dict:
    names = list(mech.end_effectors)
    if mech.is_pm2e:
        if explicit["ee"]:
            raise PoseError(None, "--ee", "this model has two end-effectors: give --ee1 and --ee2")
        if bool(explicit["ee1"]) != bool(explicit["ee2"]):
            raise PoseError(None, "--ee1/--ee2", "give both end-effector poses")
        if not explicit["ee1"]:
            return {}
        return {names[0]: parse_pose_text(explicit["ee1"], mech.planar, "--ee1"),
                names[1]: parse_pose_text(explicit["ee2"], mech.planar, "--ee2")}
    if explicit["ee1"] or explicit["ee2"]:
        raise PoseError(None, "--ee1/--ee2", "this model has one end-effector: give --ee")
    return {mech.end_effector.name: parse_pose_text(explicit["ee"], mech.planar)} if explicit["ee"] else {}


def vector_text(values) -> str:
    return ", ".join(f"{v:g}" for v in values)


def points_json(mech, cfg, frame):
    """The point(s) the matrix refers to: one list (PM) or one per end-effector (PM2E)."""
    points = [M.translation.tolist() for M in frame_points(mech, cfg, frame)]
    if not mech.is_pm2e:
        return points[0]
    return dict(zip(mech.end_effectors, points))


def pose_line(mech, cfg) -> str:
    name = f"pose '{cfg.pose_name}'" if cfg.pose_name else "pose"
    coords = "; ".join(f"{ee}: {pose_text(M, mech.planar)}" for ee, M in cfg.ee.items())
    return f"{mech.name}  {name}: {coords}  (loop residual {cfg.residual:.2g} m)"


def frame_line(mech, cfg, frame: str) -> str:
    if not mech.is_pm2e and frame == "ee":
        return f"reference point: ({vector_text(cfg.reference_point(mech.end_effector.name))}) m, world axes"
    many = mech.is_pm2e
    what = {"ee": "end-effector reference points, world axes",
            "world": f"the point{'s' if many else ''} that coincide{'' if many else 's'} with the world origin, "
                     "world axes (the thesis's K^O)",
            "measurement": f"measurement frame{'s' if many else ''} (Eq. 6.26)"}[frame]
    points = "; ".join(f"{n}: ({vector_text(M.translation)}) m{axes_text(M)}"
                       for n, M in zip(mech.end_effectors, frame_points(mech, cfg, frame)))
    return f"frame: {frame}, {what}: {points}"


def axes_text(M) -> str:
    """How a frame's axes sit in the world: nothing for world axes, else its roll-pitch-yaw (rad)."""
    if np.allclose(M.rotation, np.eye(3), atol=1e-12):
        return ", world axes"
    return ", axes at rpy " + vector_text(np.round(pin.rpy.matrixToRpy(M.rotation), 12) + 0.0) + " rad"


def model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", help="model file: a URDF with pm2e elements, or a <pm2e:extension> sidecar")
    p.add_argument("--extension", help="sidecar <pm2e:extension> file for a plain URDF")
    p.add_argument("--joint-stiffness", metavar="SPEC",
                   help="NAME=K[@REST],... actuated joint stiffness (N/m or N m/rad); NAME '*' = every "
                        "chain joint without a role; without @REST the joint holds its current position")
    p.add_argument("--ee-link", metavar="LINK", help="end-effector link, for a model that declares none")


def pose_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--pose", help="named pose of the model")
    p.add_argument("--ee", help="explicit EE pose: planar x=..,y=..,rz=..; spatial x,y,z (m), roll,pitch,yaw "
                   "(rad, URDF rpy); omitted coordinates are 0")
    p.add_argument("--ee1", help="explicit pose of the first end-effector of a PM2E (as --ee)")
    p.add_argument("--ee2", help="explicit pose of the second end-effector of a PM2E (as --ee)")
    p.add_argument("--joints", metavar="SPEC", help="NAME=VALUE,... joint values: the pose of a serial arm, "
                   "or assembly seeds that pick the branch of a parallel one")
    p.add_argument("--frame", choices=FRAMES, default="ee", help="matrices and wrenches at the EE "
                   "reference point(s) with world axes (ee, default), in the model's measurement frame(s) "
                   "(measurement: the sensor frames, Eq. 6.26) or at the point(s) coinciding with the world "
                   "origin (world)")
