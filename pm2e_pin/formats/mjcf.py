"""MJCF (MuJoCo) models, read as MuJoCo defines them (its XML reference; ``mujoco`` is the reference
of the tests, never used here).

The file's tree (:mod:`.mjcf_tree`: bodies, frames, joints, sites, defaults and angle conventions
as MuJoCo's compiler applies them) is written as the URDF of a pm2e model, each URDF joint's value
MuJoCo's ``qpos``; the rest as the pm2e extension:

- ``<equality>``: a ``connect`` (``body1``/``body2`` with ``anchor`` in body1's frame, body2's point
  the one that meets it at qpos0, as MuJoCo computes it; or ``site1``/``site2``) is a ``ball`` closure
  (``point`` in a planar model) between two frames fixed on the bodies at the anchor (or the two
  sites); a ``weld`` (``body1``/``body2``: body2's pose in body1's frame is ``relpose``, default as at
  qpos0, and body2's point ``anchor`` meets body1's point ``relpose[:3]``; or the frames of
  ``site1``/``site2``) a ``weld`` closure (``planar``) between two frames that coincide when it
  holds (``torquescale`` ignored, with a note); a ``joint`` equality a coupling,
  ``q1 = sum_k polycoef[k] (q2 - q2_0)^k + q1_0`` with the joints' qpos0 (MuJoCo's formula;
  without ``joint2``, ``q1`` held at ``polycoef[0] + q1_0``). ``tendon`` and ``flex`` equalities are
  refused by name; an inactive one (``active="false"``) is left out with a note, as MuJoCo leaves
  it out of the model it simulates until it is switched on;
- a free joint is the floating joint of a body the closures hold (a platform), placed by assembly;
  one whose body nothing outside it holds (a legged robot's pelvis) is the floating base: held where
  the file puts it (qpos0), as a fixed joint, with a note, so that K is relative to it;
- joint ``stiffness``/``springref``: a spring, role ``passive_compliant`` (rest: springref); a joint
  an actuator drives (:mod:`.mjcf_actuators`): role ``actuated``, its stiffness the joint's spring,
  else its servo's; a second servo on it, or one beside its spring, and every actuator on a fixed
  tendon and every tendon spring are tendon springs (``<pm2e:tendon>``); other joints
  ``zero_stiffness``. A joint with ``ref`` != 0 is seeded at it (assembly starts from qpos0);
- ``<keyframe><key name qpos>``: a named pose by joint values (a ball's quaternion as its three
  revolutes' angles; free joints' coordinates are not used, with a note);
- a ``site`` is the end-effector reference (``--ee-link SITE``, a sidecar's end-effector, or the
  site named ``effector``).

Before anything is read, the includes are resolved under the model's folder and the elements and
numbers checked (:mod:`.mjcf_schema`). Meshes and other assets are never opened.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pinocchio as pin
from lxml import etree

from ..errors import ModelError
from ..model.urdf import read_xml
from ..model.extension import Coupling, EndEffector, Extension, JointRole, Loop, NamedPose, TendonSpring
from .mjcf_actuators import read_actuators, read_tendons, section_elements
from .mjcf_compiler import Defaults, numbers, quaternion_rotation, read_compiler
from .mjcf_schema import TINY, check_mjcf, resolve_includes, where
from .mjcf_tree import WORLD, MjTree, fixed_frame, read_tree, write_urdf

DEFAULT_SITE = "effector"
#: MuJoCo's equalities this importer reads; the others are refused by name
EQUALITIES = ("connect", "weld", "joint")
#: a closure whose frames are further apart than this at qpos0 is said to be open there (m, rad)
OPEN = 1e-9


@dataclass(frozen=True)
class Equality:
    """One active ``<equality>``: its two bodies, sites or joints (``second`` None: the world, or no
    second joint)."""

    kind: str
    name: str
    el: etree._Element
    first: str
    second: str | None
    sites: bool = False


def read_mjcf(path: str, planar: bool, ee_link: str | None) -> tuple[etree._Element, Extension, list[str]]:
    """(the URDF tree, the extension, notes on what was imported) of an MJCF file."""
    doc = resolve_includes(read_xml(path).getroot(), path)
    ignored = check_mjcf(doc, path)
    defaults = Defaults(doc)
    tree = read_tree(doc, read_compiler(doc, path), defaults, path)
    equalities, notes = read_equalities(doc, tree, defaults, path)
    floating = held_free_joints(tree, equalities)
    root = write_urdf(tree, floating, doc.get("model", Path(path).stem), path)
    loops = []
    for eq in equalities:
        if eq.kind != "joint":
            loop, note = closure(root, tree, eq, planar, path)
            loops.append(loop)
            notes += [note] if note else []
    couplings = tuple(coupling(tree, eq, path) for eq in equalities if eq.kind == "joint")
    fixed, spatial = read_tendons(doc, tree, defaults, path)
    actuators = read_actuators(doc, tree, fixed, spatial, defaults, path)
    roles, tendons, role_note = joint_roles(tree, actuators, fixed, path)
    poses, pose_notes = keyframes(doc, tree, path)
    poses = {name: motor_pose(p, roles) for name, p in poses.items()}
    ees = ()
    if ee_link is None and DEFAULT_SITE in tree.sites:
        ees = (EndEffector(DEFAULT_SITE, DEFAULT_SITE, where=f"site '{DEFAULT_SITE}' (the default end-effector site)"),)
    first = (f"MJCF read as MuJoCo defines it: {Path(path).name}: {len(tree.bodies) - 1} bodies, "
             f"{len(tree.joints)} joints; {sum(e.kind == 'connect' for e in equalities)} connect and "
             f"{sum(e.kind == 'weld' for e in equalities)} weld equalities as closures, {len(couplings)} joint "
             f"equalities as couplings, {len(tendons)} tendon springs")
    notes = [first, role_note] + base_notes(tree, floating) + notes + pose_notes
    ext = Extension(planar=planar, end_effectors=ees, loops=tuple(loops), joints=roles, poses=poses,
                    couplings=couplings, tendons=tuple(tendons))
    return root, ext, notes + ignored


# ----------------------------------------------------------------------------- equalities


def read_equalities(doc: etree._Element, tree: MjTree, defaults: Defaults, path: str) -> tuple[list, list[str]]:
    """The active equalities, each checked (names that exist, MuJoCo's attribute sets), and notes on
    the inactive ones left out."""
    out, notes, count = [], [], {}
    for el in section_elements(doc, "equality"):
        if el.tag not in EQUALITIES:
            raise ModelError(path, where(el), f"an MJCF {el.tag} equality cannot be represented: pm2e-pin reads "
                             "connect, weld and joint equalities")
        count[el.tag] = count.get(el.tag, 0) + 1
        name = el.get("name") or f"{el.tag}{count[el.tag]}"
        active = defaults.get(el, "active", "equality") or "true"
        if active not in ("true", "false"):
            raise ModelError(path, where(el), f"active='{active}' is not true or false")
        if active == "false":
            notes.append(f"equality '{name}' ({where(el)}) is inactive (active='false'): left out, as MuJoCo "
                         "simulates the model without it until it is switched on")
            continue
        out.append(_joint_equality(el, name, tree, path) if el.tag == "joint" else _body_equality(el, name, tree, path))
    return out, notes


def _body_equality(el, name: str, tree: MjTree, path: str) -> Equality:
    bodies = [el.get(a) for a in ("body1", "body2")]
    sites = [el.get(a) for a in ("site1", "site2")]
    body_set = bodies[0] is not None and (el.tag == "weld" or el.get("anchor") is not None)
    if any(s is not None for s in sites) and (any(b is not None for b in bodies) or el.get("anchor") is not None):
        raise ModelError(path, where(el), "give body1= (body2=, anchor=) or site1= and site2=, not both (MuJoCo "
                         "refuses it too)")
    if body_set:
        for b in bodies:
            if b is not None and b not in tree.bodies:
                raise ModelError(path, where(el), f"body '{b}' is not a body of the model")
        if bodies[0] == (bodies[1] or WORLD):
            raise ModelError(path, where(el), f"body1 and body2 are the same body '{bodies[0]}'")
        return Equality(el.tag, name, el, bodies[0], bodies[1] or WORLD)
    if None in sites:
        need = "body1= and anchor=" if el.tag == "connect" else "body1="
        raise ModelError(path, where(el), f"a {el.tag} needs {need} (body2= is the world by default), or site1= and "
                         "site2=")
    for s in sites:
        if s not in tree.sites:
            raise ModelError(path, where(el), f"site '{s}' is not a named site of the model")
    return Equality(el.tag, name, el, sites[0], sites[1], sites=True)


def _joint_equality(el, name: str, tree: MjTree, path: str) -> Equality:
    if el.get("joint1") is None:
        raise ModelError(path, where(el), "a joint equality needs joint1=")
    for attr in ("joint1", "joint2"):
        joint = el.get(attr)
        if joint is None:
            continue
        if joint not in tree.joints:
            raise ModelError(path, where(el), f"{attr}='{joint}' is not a joint of the model")
        if tree.joints[joint].kind not in ("hinge", "slide"):
            raise ModelError(path, where(el), f"{attr}='{joint}' is a {tree.joints[joint].kind} joint: a joint "
                             "equality couples hinge and slide joints (MuJoCo refuses the others too)")
    if el.get("joint1") == el.get("joint2"):
        raise ModelError(path, where(el), f"joint '{el.get('joint1')}' is coupled to itself")
    return Equality("joint", name, el, el.get("joint1"), el.get("joint2"))


def held_free_joints(tree: MjTree, equalities: list[Equality]) -> set[str]:
    """The free joints whose bodies an equality holds to something outside them: they stay floating
    (assembly places the body); the others are the floating bases, held fixed."""
    held = set()
    for j in tree.joints.values():
        if j.kind != "free":
            continue
        inside = tree.subtree(j.body)
        for eq in equalities:
            if eq.kind == "joint":
                continue
            ends = [tree.sites[n][0] if eq.sites else n for n in (eq.first, eq.second)]
            if (ends[0] in inside) != (ends[1] in inside):
                held.add(j.name)
    return held


def base_notes(tree: MjTree, floating: set[str]) -> list[str]:
    return [f"free joint '{j.name}' of body '{j.body}': the floating base, held where the file puts it (its "
            "pose as written, MuJoCo's qpos0) by a fixed joint, so that K is relative to it"
            for j in tree.joints.values() if j.kind == "free" and j.name not in floating]


def closure(root: etree._Element, tree: MjTree, eq: Equality, planar: bool, path: str) -> tuple[Loop, str | None]:
    """The loop of a connect or weld (module docstring), and a note if its frames are apart at qpos0 or
    something of it is ignored."""
    kind = {"connect": "point" if planar else "ball", "weld": "planar" if planar else "weld"}[eq.kind]
    at = where(eq.el)
    notes = []
    if eq.el.get("torquescale") is not None:
        notes.append(f"equality '{eq.name}' ({at}): torquescale ignored (the weld is rigid)")
    if eq.sites:
        a, b = eq.first, eq.second
        Ma, Mb = tree.placement(a), tree.placement(b)
    else:
        X1, X2 = tree.placement(eq.first), tree.placement(eq.second)
        if eq.kind == "connect":
            anchor = numbers(eq.el.get("anchor"), 3, eq.el, "anchor", path)
            on_a, on_b = pin.SE3(np.eye(3), anchor), pin.SE3(np.eye(3), X2.actInv(X1.act(anchor)))
        else:
            on_a, on_b = _weld_frames(eq.el, X1, X2, path)
        a = fixed_frame(root, eq.first, f"{eq.name}__a", on_a, path, eq.el)
        b = fixed_frame(root, eq.second, f"{eq.name}__b", on_b, path, eq.el)
        Ma, Mb = X1 * on_a, X2 * on_b
    gap = float(np.linalg.norm(Ma.translation - Mb.translation))
    turn = float(np.linalg.norm(pin.log3(Ma.rotation.T @ Mb.rotation))) if eq.kind == "weld" else 0.0
    if gap > OPEN or turn > OPEN:
        notes.append(f"equality '{eq.name}' ({at}): its frames are {gap:.3g} m apart"
                     + (f", turned by {turn:.3g} rad" if eq.kind == "weld" else "")
                     + " as the file places them (qpos0): assembly starts from there")
    return Loop(eq.name, kind, a, b, at), "; ".join(notes) or None


def _weld_frames(el, X1: pin.SE3, X2: pin.SE3, path: str) -> tuple[pin.SE3, pin.SE3]:
    """A weld's frames on body1 and body2 (MuJoCo: body1's point ``relpose[:3]`` meets body2's point
    ``anchor``, body2 turned by ``relpose[3:]`` from body1; a relpose whose quaternion is zero, MuJoCo's
    default, means as at qpos0)."""
    anchor = numbers(el.get("anchor"), 3, el, "anchor", path) if el.get("anchor") is not None else np.zeros(3)
    relpose = numbers(el.get("relpose"), 7, el, "relpose", path) if el.get("relpose") is not None else np.zeros(7)
    if np.linalg.norm(relpose[3:]) < TINY:
        return pin.SE3(X1.rotation.T @ X2.rotation, X1.actInv(X2.act(anchor))), pin.SE3(np.eye(3), anchor)
    return pin.SE3(quaternion_rotation(relpose[3:]), relpose[:3]), pin.SE3(np.eye(3), anchor)


def coupling(tree: MjTree, eq: Equality, path: str) -> Coupling:
    """A joint equality as a :class:`Coupling` (MuJoCo's polycoef, default ``0 1 0 0 0``, the numbers
    given replacing the first ones)."""
    polycoef = [0.0, 1.0, 0.0, 0.0, 0.0]
    if eq.el.get("polycoef") is not None:
        given = numbers(eq.el.get("polycoef"), (1, 5), eq.el, "polycoef", path)
        polycoef[:len(given)] = [float(v) for v in given]
    while len(polycoef) > 1 and polycoef[-1] == 0:
        polycoef.pop()
    if eq.second is None:
        polycoef = polycoef[:1]
    to_ref = tree.joints[eq.second].ref if eq.second is not None else 0.0
    return Coupling(eq.name, eq.first, eq.second, tuple(polycoef), where(eq.el), tree.joints[eq.first].ref, to_ref)


# ----------------------------------------------------------------------------- roles, tendons, poses


def joint_roles(tree: MjTree, actuators: list, fixed: dict, path: str) -> tuple[dict, list, str]:
    """(the URDF joints' roles, the tendon springs, a note) from the joints' springs, the actuators
    and the fixed tendons (module docstring)."""
    file = Path(path).name
    by_joint: dict[str, list] = {}
    for a in actuators:
        if a.joint is not None:
            by_joint.setdefault(a.joint, []).append(a)
    tendons = [TendonSpring(t.name, t.terms, t.stiffness, t.rest, where(t.el))
               for t in fixed.values() if t.stiffness > 0]
    tendons += [TendonSpring(a.name, fixed[a.tendon].terms, a.stiffness, None, where(a.el))
                for a in actuators if a.tendon is not None and a.stiffness > 0]
    roles, said = {}, []
    for j in tree.joints.values():
        at = f"{file}: {where(j.el)}"
        seed = j.ref if j.ref != 0 else None
        if j.kind == "ball":
            if j.stiffness:
                raise ModelError(path, where(j.el), "a ball joint with stiffness: not supported")
            roles.update({n: JointRole(n, "zero_stiffness", where=f"ball joint '{j.name}'") for n in j.urdf_joints})
            continue
        if j.kind == "free":
            continue
        acts = by_joint.get(j.name, [])
        servos = [a for a in acts if a.stiffness > 0]
        if acts:
            if j.stiffness > 0:
                k, rest, extra = j.stiffness, j.springref, servos
            else:
                k, rest, extra = (servos[0].stiffness, None, servos[1:]) if servos else (None, None, [])
            roles[j.name] = JointRole(j.name, "actuated", k, rest, seed, f"{file}: {where(acts[0].el)}")
            tendons += [TendonSpring(a.name, ((j.name, 1.0),), a.stiffness, None, where(a.el)) for a in extra]
            said.append(f"{j.name} (actuated{f', k = {k:g}' if k else ', no stiffness'})")
        elif j.stiffness > 0:
            roles[j.name] = JointRole(j.name, "passive_compliant", j.stiffness, j.springref, seed, at)
            said.append(f"{j.name} (spring, k = {j.stiffness:g}, springref {j.springref:g})")
        else:
            roles[j.name] = JointRole(j.name, "zero_stiffness", seed=seed, where=at)
    note = (f"roles from joint stiffness/springref and <actuator>: {', '.join(said) or 'no springs'}; the other "
            "joints of zero stiffness")
    if any(t.rest is None for t in tendons):
        note += ("; a servo holds its joint or tendon where the analysed pose puts it (its reference, ctrl, is not "
                 "part of the model)")
    return roles, tendons, note


def keyframes(doc: etree._Element, tree: MjTree, path: str) -> tuple[dict, list[str]]:
    """The ``<key>`` elements as named poses by joint values (qpos given in part: the rest at qpos0,
    as MuJoCo fills it)."""
    poses = {}
    for k, key in enumerate(el for section in doc.findall("keyframe") for el in section.findall("key")):
        name = key.get("name") or f"key{k}"
        if name in poses:
            raise ModelError(path, where(key), f"a second keyframe named '{name}'")
        qpos = tree.qpos0()
        text = key.get("qpos")
        if text is not None and text.split():
            values = numbers(text, (1, len(text.split())), key, "qpos", path)
            if len(values) > tree.nq:
                raise ModelError(path, where(key), f"qpos has {len(values)} numbers, the model {tree.nq} (MuJoCo "
                                 "refuses it too)")
            qpos[:len(values)] = values
        _check_quaternions(tree, qpos, key, path)
        poses[name] = NamedPose(name, {}, tree.joint_values(qpos), f"{Path(path).name}: {where(key)}")
    notes = []
    if poses:
        free = [j.name for j in tree.joints.values() if j.kind == "free"]
        notes.append(f"poses from <keyframe>: {', '.join(poses)} (the joints' qpos"
                     + (f"; the free joints' {', '.join(free)} are not used: a base stays where the file puts it, "
                        "a floating body is placed by assembly)" if free else ")"))
    return poses, notes


def motor_pose(pose: NamedPose, roles: dict) -> NamedPose:
    """A keyframe as a pose by its motors: the actuated joints' values held, the others' a starting guess
    for the assembly (a keyframe's loops are often open by a millimetre). Without motors, every value is held."""
    motors = {n: v for n, v in pose.joints.items() if n in roles and roles[n].role == "actuated"}
    if not motors:
        return pose
    return replace(pose, joints=motors, seeds={n: v for n, v in pose.joints.items() if n not in motors})


def _check_quaternions(tree: MjTree, qpos: np.ndarray, key, path: str) -> None:
    adr = 0
    for j in tree.joints.values():
        size = {"ball": 4, "free": 7}.get(j.kind, 1)
        if j.kind in ("ball", "free") and not np.linalg.norm(qpos[adr + size - 4:adr + size]) > 0:
            raise ModelError(path, where(key), f"qpos: joint '{j.name}' has a zero quaternion")
        adr += size
