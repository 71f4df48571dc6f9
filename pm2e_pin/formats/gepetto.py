"""Gepetto's "extended URDF" (example-parallel-robots): a URDF tree plus ``robot.yaml``.

The YAML lists the closed loops as pairs of frames that coincide (``closed_loop: [[A, B], ...]``),
their ``type`` (``6d``: the frames weld; ``3d``: their origins meet, a ball joint), the motors
(``name_mot``: the actuated joints) and joints to replace (``joint_name``/``joint_type``:
``SPHERICAL``, ``CARDAN`` or ``FIXED``, as Gepetto's loader replaces them).

The frames are Pinocchio frames of the URDF: links, or (most often) joints, such as
``closedloop1_A`` for a ``<joint>``. Pinocchio puts a joint's frame where its child link's frame
is (a moving joint's frame at its origin in the parent, moved by the joint; a fixed joint's at the
origin too), so a joint's frame is its child link. An export is not drawn closed: at the
neutral configuration (all joints zero) the loops are open, and Gepetto's toolbox solves the
closures from it. So does pm2e: the home pose is the closed configuration nearest the neutral one
(assembly from it, nothing held; ``--joints`` then poses the motors, held, from there); only a pair
that cannot close is an error, naming both frames and their distance.

A spherical joint becomes three revolutes about the joint's x, y, z (``NAME_X``, ``NAME_Y``,
``NAME_Z``, at its origin: the same motion near the neutral configuration, singular only at
``NAME_Y`` = +-pi/2), a cardan two (``NAME_X``, ``NAME_Y``), as Gepetto's loader builds its
cardan. The end-effector is the link named ``effector`` (or ``eff``) unless a sidecar or
``--ee-link`` names another. What the format does not say (the motors' stiffness, the other
joints' roles, named poses) comes from a sidecar or the command line; every other joint is of
zero stiffness.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from lxml import etree

from ..errors import ModelError
from ..files import read_text
from ..model.urdf import CONTINUOUS_LIMIT, read_urdf_tree, read_xml
from ..model.extension import EndEffector, Extension, JointRole, Loop, NamedPose

KNOWN_KEYS = ("closed_loop", "type", "name_mot", "joint_name", "joint_type")
TYPES = {"6d": ("weld", "planar"), "3d": ("ball", "point")}  # (spatial, planar)
EFFECTOR_NAMES = ("effector", "eff")
#: Gepetto's joint replacements: the revolute axes (in the joint's frame) that realise each, or
#: None for a fixed joint
REPLACEMENTS = {"SPHERICAL": ("X", "Y", "Z"), "CARDAN": ("X", "Y"), "FIXED": None}
AXES = {"X": "1 0 0", "Y": "0 1 0", "Z": "0 0 1"}
#: a closures file is a few lines; more than this is not one
MAX_YAML_BYTES = 1 << 20


def closures_file(urdf: str) -> str | None:
    """The YAML beside a URDF: ``NAME.yaml`` for ``NAME.urdf``, else ``robot.yaml``; None if neither."""
    p = Path(urdf)
    for candidate in (p.with_suffix(".yaml"), p.parent / "robot.yaml"):
        if candidate.is_file():
            return str(candidate)
    return None


def read_yaml(path: str):
    """The YAML document of a file (``yaml.safe_load``: no Python objects), read whole up to
    :data:`MAX_YAML_BYTES` (``/dev/urandom`` is not a closures file); a file that is not UTF-8,
    not YAML or nested too deeply raises :class:`ModelError` naming its line."""
    import yaml
    text = read_text(path, "closures file", ModelError, MAX_YAML_BYTES, hint=": not a YAML closures file")
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or str(exc)
        line = f"line {mark.line + 1}" if mark else (f"line {text[:exc.position].count(chr(10)) + 1}"
                                                    if isinstance(getattr(exc, "position", None), int) else None)
        raise ModelError(path, line, f"not valid YAML ({problem})") from None
    except RecursionError:
        raise ModelError(path, None, "the YAML is nested too deeply for a closures file") from None


def read_closures(path: str) -> dict:
    """The YAML, checked: lists of the right lengths and kinds; each problem names the key."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ModelError(path, None, "the closures file must be a mapping with closed_loop, type and name_mot")
    unknown = [k for k in data if k not in KNOWN_KEYS]
    if unknown:
        raise ModelError(path, short(unknown[0]), f"unknown key (known: {', '.join(KNOWN_KEYS)})")
    loops = data.get("closed_loop") or []
    types = data.get("type") or []
    if not isinstance(loops, list) or not all(isinstance(p, list) and len(p) == 2 and all(isinstance(f, str) for f in p)
                                              for p in loops):
        raise ModelError(path, "closed_loop", "must be a list of [frameA, frameB] pairs of frames (links or joints)")
    if not isinstance(types, list) or len(types) != len(loops):
        raise ModelError(path, "type", f"must list one type ('6d' or '3d') per closed loop ({len(loops)})")
    for k, t in enumerate(types):
        if not isinstance(t, str) or t.lower() not in TYPES:
            shown = f"'{short(t)}'" if isinstance(t, str) else short(t)
            raise ModelError(path, f"type[{k}]", f"{shown} is not '6d' or '3d'")
    motors = data.get("name_mot") or []
    if not isinstance(motors, list) or not all(isinstance(m, str) for m in motors):
        raise ModelError(path, "name_mot", "must be a list of joint names")
    replaced = data.get("joint_name") or []
    kinds = data.get("joint_type") or []
    if not isinstance(replaced, list) or not all(isinstance(j, str) for j in replaced):
        raise ModelError(path, "joint_name", "must be a list of joint names")
    if not isinstance(kinds, list) or len(kinds) != len(replaced):
        raise ModelError(path, "joint_type", f"must list one type per joint_name ({len(replaced)})")
    for k, t in enumerate(kinds):
        if not isinstance(t, str) or t.upper() not in REPLACEMENTS:
            shown = f"'{short(t)}'" if isinstance(t, str) else short(t)
            raise ModelError(path, f"joint_type[{k}]", f"{shown} is not one of {', '.join(REPLACEMENTS)}")
    return {"closed_loop": loops, "type": [t.lower() for t in types], "name_mot": motors,
            "joint_name": replaced, "joint_type": [t.upper() for t in kinds]}


def short(value) -> str:
    """A YAML value as a short text (aliases may make a small file a huge structure: it is not
    expanded)."""
    return value[:60] if isinstance(value, str) else f"a {type(value).__name__}"


def read_gepetto(urdf: str, yaml_path: str, planar: bool) -> tuple[etree._Element, Extension, list[str]]:
    """The URDF tree (revolutes and prismatics without lower/upper limits made unlimited, Gepetto's joint
    replacements made) and the extension the YAML gives: loops between the links that carry the
    named frames, the motors as actuated joints, the others of zero stiffness, the effector, and
    the home pose: the loops closed by assembly from the neutral configuration."""
    root = read_xml(urdf).getroot()
    read_urdf_tree(root, urdf)  # the file's own problems (a link or joint named twice) first, by line
    notes = []
    unlimited = []
    for el in root.findall("joint"):
        limit = el.find("limit")
        if el.get("type") in ("revolute", "prismatic") and limit is not None and limit.get("lower") is None \
                and limit.get("upper") is None:  # URDF's default is [0, 0]; an export means no limit
            limit.set("lower", repr(-CONTINUOUS_LIMIT))
            limit.set("upper", repr(CONTINUOUS_LIMIT))
            unlimited.append(el.get("name"))
    if unlimited:
        notes.append(f"revolute and prismatic joints without lower/upper limits taken as unlimited: "
                     f"{', '.join(unlimited)}")
    spec = read_closures(yaml_path)
    name = Path(yaml_path).name
    frames = frame_links(root)
    loops = []
    for k, ((a, b), t) in enumerate(zip(spec["closed_loop"], spec["type"])):
        where = f"{name}: closed_loop[{k}] ['{a}', '{b}']"
        for frame in (a, b):
            if frame not in frames:
                raise ModelError(yaml_path, f"closed_loop[{k}]", f"frame '{frame}' is neither a link nor a joint "
                                 f"of {Path(urdf).name}")
        kind = TYPES[t][1 if planar else 0]
        loops.append(Loop(f"{a}__{b}", kind, frames[a], frames[b], where))
    notes += replace_joints(root, spec, yaml_path, Path(urdf).name)
    links = {el.get("name") for el in root.findall("link")}
    joints = {el.get("name"): el.get("type") for el in root.findall("joint")}
    roles = {}
    for m in spec["name_mot"]:
        if joints.get(m) not in ("revolute", "continuous", "prismatic"):
            raise ModelError(yaml_path, "name_mot", f"'{m}' is not a revolute or prismatic joint of {Path(urdf).name}")
        roles[m] = JointRole(m, "actuated", None, None, None,
                             f"{name}: name_mot '{m}' (its stiffness: --joint-stiffness or a sidecar)")
    for j, kind in joints.items():
        if kind in ("revolute", "continuous", "prismatic") and j not in roles:
            roles[j] = JointRole(j, "zero_stiffness", where=f"{name} (not a motor)")
    effector = next((n for n in EFFECTOR_NAMES if n in links), None)
    ees = (EndEffector(effector, effector, where=f"link '{effector}' (Gepetto's effector)"),) if effector else ()
    poses, home = {}, None
    if loops:  # the neutral configuration is a guess: the loops closed from it (--joints then poses the motors)
        poses = {"home": NamedPose("home", {}, {}, f"{name}: the loops closed from the neutral configuration")}
        home = "home"
        notes.append("pose 'home': the loops closed from the neutral configuration (all joints zero, the loops open "
                     "as drawn) as the starting guess, nothing held: the nearest closed configuration; --joints "
                     "poses the motors from there")
    notes.insert(0, f"Gepetto's URDF + YAML: {Path(urdf).name} with closures from {name}: "
                 f"{len(loops)} closed loop(s) ({', '.join(f'{t}: {lp.kind}' for t, lp in zip(spec['type'], loops))}), "
                 f"motors {', '.join(spec['name_mot']) or 'none'} (actuated)")
    return root, Extension(planar=planar, end_effectors=ees, loops=tuple(loops), joints=roles, poses=poses,
                           home=home), notes


def frame_links(root: etree._Element) -> dict[str, str]:
    """Pinocchio frame name -> the link whose frame it is: a link is its own; a joint's frame (moving
    or fixed) is where Pinocchio puts its child link's frame (the URDF's child frame is the joint
    frame), so a joint's name stands for its child link."""
    out = {el.get("name"): el.get("name") for el in root.findall("link")}
    for el in root.findall("joint"):
        child = el.find("child")
        if child is not None and el.get("name") not in out:
            out[el.get("name")] = child.get("link")
    return out


def replace_joints(root: etree._Element, spec: dict, yaml_path: str, urdf_name: str) -> list[str]:
    """Gepetto's ``joint_name``/``joint_type``: a spherical joint as three revolutes about its
    frame's x, y, z at its origin, a cardan as two (x, y), a fixed joint fixed; the notes."""
    by_name = {el.get("name"): el for el in root.findall("joint")}
    links = {el.get("name") for el in root.findall("link")}
    done = []
    for k, (jname, kind) in enumerate(zip(spec["joint_name"], spec["joint_type"])):
        el = by_name.get(jname)
        if el is None:
            raise ModelError(yaml_path, f"joint_name[{k}]", f"'{jname}' is not a joint of {urdf_name}")
        if jname in spec["name_mot"]:
            raise ModelError(yaml_path, f"joint_name[{k}]", f"'{jname}' is a motor (name_mot): it cannot be "
                             f"replaced by a {kind.lower()} joint")
        axes = REPLACEMENTS[kind]
        for sub in ("axis", "limit", "mimic"):
            for e in el.findall(sub):
                el.remove(e)
        if axes is None:
            el.set("type", "fixed")
            done.append(f"{jname} fixed")
            continue
        parent, child = el.find("parent").get("link"), el.find("child").get("link")
        names = [f"{jname}_{a}" for a in axes]
        inner = [f"{jname}__pm2e_{a}" for a in axes[:-1]]
        for n in names[1:] + inner:
            if n in by_name or n in links:
                raise ModelError(yaml_path, f"joint_name[{k}]", f"replacing '{jname}' needs the name '{n}', which "
                                 f"{urdf_name} already uses")
        chain = [parent] + inner + [child]
        for n in inner:
            etree.SubElement(root, "link", name=n)
        for i, (n, a) in enumerate(zip(names, axes)):
            j = el if i == 0 else etree.SubElement(root, "joint")
            j.set("name", n)
            j.set("type", "revolute")
            if i > 0:
                etree.SubElement(j, "parent", link=chain[i])
                etree.SubElement(j, "child", link=chain[i + 1])
            else:
                j.find("child").set("link", chain[1])
            etree.SubElement(j, "axis", xyz=AXES[a])
            etree.SubElement(j, "limit", lower=repr(-CONTINUOUS_LIMIT), upper=repr(CONTINUOUS_LIMIT),
                             effort="0", velocity="0")
        done.append(f"{jname} {kind.lower()} ({', '.join(names)})")
    return [f"{Path(yaml_path).name}: joints replaced as Gepetto's loader does: {'; '.join(done)}"] if done else []


def merge_roles(ext: Extension, roles: dict) -> Extension:
    joints = dict(ext.joints)
    joints.update(roles)
    return replace(ext, joints=joints)
