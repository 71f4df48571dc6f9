"""What the commands share: reading the model, the pose options, the lines that say where a
matrix is, and the names of the loading variants."""
from __future__ import annotations

import argparse
import math

import numpy as np
import pinocchio as pin

from ..errors import Pm2eError, PoseError, StiffnessError
from ..labelled import LabelledVector  # noqa: F401 - re-exported for the commands
from ..model.extension import JointRole
from ..model.mechanism import Mechanism, joint_problem
from ..model.poses import Pose, named_pose, parse_pose_text, pose_text
from ..statics.frames import FRAMES, frame_points

LOADING_HELP = {
    "thesis": "Jacobian-derivative term as in the thesis (attachment vectors a_i held constant)",
    "exact": "tangent stiffness of the elastic model at its equilibrium (reference point fixed on the EE body; "
             "equals finite differences)",
    "none": "no loading term, J_e^-T K_qe J_e^-1 (Eq. 2.59)",
}


def parse_joint_stiffness(text: str) -> dict[str, JointRole]:
    """``NAME=K[@REST],...`` (``*`` for every chain joint without a role) -> actuated roles."""
    roles = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        if "=" not in item:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}' is not NAME=K or NAME=K@REST")
        name, value = (part.strip() for part in item.split("=", 1))
        k_text, _, rest_text = value.partition("@")
        try:
            k = float(k_text)
            rest = float(rest_text) if rest_text else None
        except ValueError:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be numbers") from None
        if not name:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': no joint name")
        if not (np.isfinite(k) and (rest is None or np.isfinite(rest))):
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness and rest must be finite numbers")
        if not k > 0:
            raise Pm2eError(None, "--joint-stiffness", f"'{item}': stiffness must be positive")
        if name in roles:
            raise Pm2eError(None, "--joint-stiffness", f"joint '{name}' given twice")
        roles[name] = JointRole(name, "actuated", k, rest, None, "--joint-stiffness")
    return roles


def joint_roles(args) -> dict[str, JointRole] | None:
    """The roles the command line gives: ``--joint-stiffness`` (actuated) and ``--lock NAMES`` (locked:
    held rigid, a locked motor or a brake)."""
    roles = parse_joint_stiffness(args.joint_stiffness) if getattr(args, "joint_stiffness", None) else {}
    for name in filter(None, (s.strip() for s in (getattr(args, "lock", None) or "").split(","))):
        if name in roles:
            what = "--lock" if roles[name].where == "--lock" else "--joint-stiffness"
            raise Pm2eError(None, "--lock", f"joint '{name}' is also given by {what}")
        roles[name] = JointRole(name, "locked", None, None, None, "--lock")
    return roles or None




def load_model(args) -> Mechanism:
    """The mechanism of the command line's model file, in any format (:func:`pm2e_pin.formats.load_mechanism`)."""
    from ..formats import load_mechanism
    from ..model.overrides import parse_set
    overrides = joint_roles(args)
    changes = parse_set(args.set) if getattr(args, "set", None) else None
    return load_mechanism(args.model, extension=args.extension, joint_stiffness=overrides,
                          end_effector_link=args.ee_link, ee_directions=getattr(args, "ee_directions", None),
                          closures=getattr(args, "closures", None), overrides=changes)


def load_model_design(args):
    """The command line's model as a :class:`~pm2e_pin.model.overrides.Design` (a sweep's designs) and
    the ``--set`` changes it starts from (resolved names -> values)."""
    from ..formats import load_design
    from ..model.overrides import parse_set
    roles = joint_roles(args)
    design = load_design(args.model, extension=args.extension, joint_stiffness=roles, end_effector_link=args.ee_link,
                         ee_directions=getattr(args, "ee_directions", None), closures=getattr(args, "closures", None))
    return design, design.resolve(parse_set(args.set)) if getattr(args, "set", None) else {}


def parse_joint_values(mech: Mechanism, text: str) -> dict[str, float]:
    """``NAME=VALUE,...`` (rad, m) for revolute and prismatic joints; each joint once, finite values."""
    values = {}
    for item in filter(None, (s.strip() for s in text.split(","))):
        name, sep, value = (part.strip() for part in item.partition("="))
        if not sep:
            raise PoseError(None, "--joints", f"'{item}' is not NAME=VALUE")
        problem = joint_problem(mech.model, mech.joints, name)
        if problem:
            raise PoseError(mech.files, "--joints", problem)
        if name in values:
            raise PoseError(None, "--joints", f"joint '{name}' given twice")
        try:
            values[name] = float(value)
        except ValueError:
            raise PoseError(None, "--joints", f"'{value}' is not a number") from None
        if not np.isfinite(values[name]):
            raise PoseError(None, "--joints", f"'{item}': the value is not finite")
    return values


def configuration_from_args(mech: Mechanism, args):
    """The assembled configuration of the command line's pose. ``--joints`` alone poses a parallel
    mechanism by forward kinematics from the home configuration, ``--pose NAME --joints ...`` from
    that named pose's (the branch nearest it)."""
    from ..kinematics.assembly import assemble
    joints_only = args.joints and not any(getattr(args, k, None) for k in ("ee", "ee1", "ee2"))
    if args.pose and joints_only and mech.loops:
        start = assemble(mech, named_pose(mech, args.pose))
        return assemble(mech, Pose({}, None, parse_joint_values(mech, args.joints)), start=start)
    return assemble(mech, pose_from_args(mech, args))


def pose_from_args(mech: Mechanism, args, option: str = "pose") -> Pose:
    """The pose of the command line: a name, or explicit EE placements (--ee, or --ee1 and --ee2
    for a PM2E) and joint values (alone, for a parallel mechanism: its forward kinematics)."""
    name = getattr(args, option)
    explicit = {k: getattr(args, k, None) for k in ("ee", "ee1", "ee2", "joints")}
    if name and option == "pose" and any(explicit.values()):
        raise PoseError(None, "--pose", "give a pose name, or an explicit --ee / --ee1 --ee2 / --joints pose, "
                        "not both (--pose NAME --joints ... poses a parallel mechanism by its joints from NAME)")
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
    p.add_argument("model", help="model file: a URDF with pm2e elements, a <pm2e:extension> sidecar, an MJCF file "
                   "(.xml), a xacro file, or a URDF with Gepetto's robot.yaml beside it")
    p.add_argument("--extension", help="sidecar <pm2e:extension> file for a plain URDF")
    p.add_argument("--joint-stiffness", metavar="SPEC",
                   help="NAME=K[@REST],... actuated joint stiffness (N/m or N m/rad); NAME '*' = every "
                        "chain joint without a role; without @REST the joint holds its current position")
    p.add_argument("--lock", metavar="NAMES", help="JOINT,... joints held rigid (a locked motor, a brake; "
                   "role=\"locked\"): at their value in the pose (--joints) or the file")
    p.add_argument("--ee-link", metavar="LINK", help="end-effector link (an MJCF site or body), for a model that "
                   "declares none; two, LINK1,LINK2, make a PM2E (a gripper's two pads)")
    p.add_argument("--ee-directions", metavar="DIRS", help="the directions the end-effector has: 'translations', "
                   "'rotations' or axes ('x y', 'rz x y'); K, the wrench and deflections are then on these, the "
                   "others constrained (as <pm2e:end_effector directions=...>)")
    p.add_argument("--closures", metavar="FILE", help="Gepetto's closed-loop YAML for a URDF (default: robot.yaml or "
                   "NAME.yaml beside NAME.urdf)")
    p.add_argument("--set", metavar="SPEC", help="NAME=VALUE,... change model parameters: JOINT.stiffness, JOINT.rest, "
                   "JOINT.origin.x|y|z|roll|pitch|yaw, BEAM.E|G|b|h|length, FLEXURE.E|G|w|t|L (SI); NAME may be a "
                   "pattern, 'leg*_r1.stiffness' ('pm2e sweep MODEL --parameters' lists them)")


def pose_args(p: argparse.ArgumentParser, frame: bool = True) -> None:
    p.add_argument("--pose", help="named pose of the model")
    p.add_argument("--ee", help="explicit EE pose: planar x=..,y=..,rz=..; spatial x,y,z (m), roll,pitch,yaw "
                   "(rad, URDF rpy); omitted coordinates are 0")
    p.add_argument("--ee1", help="explicit pose of the first end-effector of a PM2E (as --ee)")
    p.add_argument("--ee2", help="explicit pose of the second end-effector of a PM2E (as --ee)")
    p.add_argument("--joints", metavar="SPEC", help="NAME=VALUE,... joint values: the pose of a serial arm; alone, "
                   "the pose of a parallel mechanism by its (actuated) joints, by forward kinematics from the home "
                   "pose (with --pose NAME: from that pose); with --ee, seeds that pick the assembly branch")
    if frame:
        frame_arg(p)


def frame_arg(p: argparse.ArgumentParser) -> None:
    """--frame: where K and the wrenches are expressed (Eq. 6.26), for every command that analyses."""
    p.add_argument("--frame", choices=FRAMES, default="ee", help="matrices and wrenches at the EE "
                   "reference point(s) with world axes (ee, default), in the model's measurement frame(s) "
                   "(measurement: the sensor frames, Eq. 6.26) or at the point(s) coinciding with the world "
                   "origin (world)")


def analysis_args(p: argparse.ArgumentParser, moment_arm: bool = True, torsion: bool = True,
                  loading: bool = True) -> None:
    """The analysis options, declared once for every command that analyses: --loading, --moment-arm,
    --structural / --no-structural and --torsion (the options of pm2e_pin.stiffness); read back as
    one object by :func:`analysis_options`."""
    from ..model.extension import TORSION_RULES
    from ..statics.loading import LOADINGS, MOMENT_ARMS
    if loading:
        p.add_argument("--loading", choices=LOADINGS, default="thesis", help="loading term (default: thesis)")
    if moment_arm:
        p.add_argument("--moment-arm", choices=MOMENT_ARMS, default="ee",
                       help="'base': spring moment arm from the base point (Griffis-Duffy, Sect. 4.2.3)")
    p.add_argument("--structural", action=argparse.BooleanOptionalAction, default=True,
                   help="structural compliance of links and flexures (default on; off: zero stiffness in the "
                        "constrained directions, Eq. 3.18)")
    if torsion:
        p.add_argument("--torsion", choices=TORSION_RULES, help="override the beams' torsion rule: 'polar' "
                       "(Eq. 3.12 as printed) or 'saint-venant' (the rectangle's torsion constant)")


#: the analysis options of the command line (analysis_args, frame_arg, load_args' --hold), by their
#: names in argparse's namespace and in pm2e_pin.AnalysisOptions
ANALYSIS_OPTIONS = ("loading", "moment_arm", "structural", "torsion", "frame", "hold")


def analysis_options(args, loads=None, **changes):
    """The :class:`~pm2e_pin.statics.options.AnalysisOptions` of the command line: the options the
    command declared (:func:`analysis_args`, :func:`frame_arg`, :func:`load_args`), the others at
    their defaults, with ``loads`` (:func:`loads_from_args`) and ``changes``."""
    from ..statics.options import AnalysisOptions
    given = {name: getattr(args, name) for name in ANALYSIS_OPTIONS if hasattr(args, name)}
    return AnalysisOptions(**{**given, "loads": loads, **changes})


#: JSON keys whose lists run along the result's axes (entries are named by axis label)
AXIS_KEYS = ("K", "K_fd", "wrench")


def finite(data, file: str | None = None, where: str = "", axes=None):
    """``data`` (the JSON of a result) unchanged if every number in it is finite; otherwise a
    :class:`StiffnessError` naming the first entry that is not (``K[x,y]``, ``wrench[y]``): a
    non-finite number is never printed, as text or as JSON (which has no such numbers: RFC 8259)."""
    if isinstance(data, dict):
        axes = data.get("axes", axes)
        for k, v in data.items():
            finite(v, file, f"{where}.{k}" if where else str(k), axes)
    elif isinstance(data, (list, tuple)):
        by_axis = axes is not None and where.split("[")[0] in AXIS_KEYS and len(data) == len(axes)
        for i, v in enumerate(data):
            label = axes[i] if by_axis else str(i)
            finite(v, file, f"{where[:-1]},{label}]" if where.endswith("]") and by_axis else f"{where}[{label}]",
                   axes)
    elif isinstance(data, float) and not math.isfinite(data):
        raise StiffnessError(file, where, f"is {data}, not a finite number, so it is not printed (the computation "
                             "overflowed: is a stiffness or a length in the wrong unit?)")
    return data


def load_args(p: argparse.ArgumentParser, hold: bool = True) -> None:
    """--load / --ee1-load / --ee2-load, --gravity, --torques (pm2e_pin.statics.loads), and with
    ``hold`` who holds the pose against them (--hold)."""
    p.add_argument("--load", metavar="SPEC", help="external wrench on the end-effector at its reference point, "
                   "world axes: fx,fy,fz (N), mx,my,mz (N m); planar models take fx, fy, mz")
    p.add_argument("--ee1-load", metavar="SPEC", help="a PM2E: wrench on the first end-effector (as --load)")
    p.add_argument("--ee2-load", metavar="SPEC", help="a PM2E: wrench on the second end-effector (as --load)")
    p.add_argument("--gravity", metavar="G", help="gravity on every link with an <inertial>, m/s^2, world axes: "
                   "gx,gy,gz (planar models: gx,gy in the plane), e.g. 0,0,-9.81")
    p.add_argument("--torques", metavar="SPEC", help="NAME=VALUE,... torques (N m) or forces (N) on the named joints")
    if not hold:
        return
    from ..statics.loads import HOLDS
    p.add_argument("--hold", choices=HOLDS, default=HOLDS[0],
                   help="with loads, who holds the pose: the actuated joints (servos, default) or a clamp on the "
                        "end-effector(s), as in the thesis's measurements")


def loads_from_args(mech: Mechanism, args):
    """The loads of the command line (empty where none is given)."""
    from ..statics.loads import loads_from_text
    return loads_from_text(mech, args.load, (args.ee1_load, args.ee2_load), args.gravity, args.torques)


def poses(mech: Mechanism, cfg) -> dict:
    """JSON ``pose``: each end-effector's placement by coordinate name."""
    from ..model.poses import pose_dict
    return {name: pose_dict(M, mech.planar) for name, M in cfg.ee.items()}


def joint_values(mech: Mechanism, cfg) -> dict:
    """JSON ``joints``: every chain joint's value by name (m or rad)."""
    return {j.name: float(cfg.q[j.idx_q]) for c in mech.chains for j in c.joints}


def loads_json(mech: Mechanism, loads) -> dict:
    """``loads``: each source as given (empty without loads)."""
    return loads.describe(mech.planar) if loads else {}


# ----------------------------------------------------------------------------- the files a command writes

#: the options that name a file a command writes, by their names in argparse's namespace
OUTPUT_OPTIONS = {"out": "--out", "csv": "--csv", "plot": "--plot", "output": "-o", "html": "--html"}


def input_files(args, mech: Mechanism | None = None) -> list[tuple[str, str]]:
    """What a command reads, as ``(what, path)``: the model's files (those it was read from, with
    ``mech``), the expectation file beside the model, the data file, the pose list (``map --poses``)."""
    from ..check.checks import expectation_path
    model = getattr(args, "model", None)
    inputs = [("the model file" if f == model else "a file of the model", f)
              for f in (mech.source.files if mech is not None else [model] if model else [])]
    if model and expectation_path(model).is_file():
        inputs.append(("the model's expectation file", str(expectation_path(model))))
    if getattr(args, "data", None):
        inputs.append(("the data file", args.data))
    if getattr(args, "poses", None):
        inputs.append(("the pose list", args.poses))
    return inputs


def check_output_paths(args, mech: Mechanism | None = None, inputs=()) -> None:
    """Before any computation: every file the command line names to write (--out, --csv, --plot, -o,
    --html) can be written, and is neither an input (:func:`input_files`, and ``inputs``) nor another
    output (:func:`pm2e_pin.files.check_outputs`)."""
    from ..files import check_outputs
    outputs = [(option, getattr(args, key, None)) for key, option in OUTPUT_OPTIONS.items()]
    check_outputs(outputs, input_files(args, mech) + list(inputs))
