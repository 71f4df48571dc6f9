"""Reading the pm2e elements of a model file into an :class:`~.extension.Extension` (where each may
sit, their attributes and numbers checked, names unique), merging a sidecar's, and writing
couplings and tendon springs back (``pm2e export``). ``docs/model-format.md`` is the reference.
"""
from __future__ import annotations

import numpy as np
from lxml import etree

from ..errors import ModelError
from .extension import (DIRECTION_WORDS, LOOP_TYPES, NS, ROLES, TORSION_RULES, Beam, ComplianceMatrix, Coupling,
                        CrossFlexure, EndEffector, Extension, JointRole, Loop, NamedPose, Restriction, TendonSpring)
from .urdf import check_attributes, describe, read_float, read_floats, required_attribute

def pm2e_tag(el) -> str | None:
    q = etree.QName(el)
    return q.localname if q.namespace == NS else None


#: pm2e elements that hold others, and which (every other pm2e element takes no child element)
PM2E_CHILDREN = {"end_effector": ("reference", "measurement"), "pose": ("ee", "joint"), "beam": ("origin",),
                 "compliance": ("origin",), "tendon": ("term",)}


def check_placement(container: etree._Element, file: str) -> None:
    """pm2e elements sit directly in ``container`` (a <robot> or <pm2e:extension>) or in the
    pm2e element that holds them: one anywhere else (inside a <link>, a <joint>, a <pm2e:loop>)
    would be ignored by every parser, so it is an error; so is anything but pm2e elements in a
    sidecar <pm2e:extension>."""
    sidecar = pm2e_tag(container) == "extension"
    for el in container.iter():
        if not isinstance(el.tag, str) or el is container:
            continue
        parent = el.getparent()
        tag, parent_tag = pm2e_tag(el), pm2e_tag(parent)
        if parent is container:
            if sidecar and tag is None:
                raise ModelError(file, describe(el), "only pm2e elements belong in a <pm2e:extension> (the URDF's "
                                 "own elements stay in the URDF it names)")
            continue
        if tag is None and parent_tag is None:
            continue  # URDF content
        if tag is not None and parent_tag is None:
            raise ModelError(file, describe(el), f"a pm2e element inside {describe(parent)} is ignored: put it "
                             f"directly in {describe(container)}")
        allowed = PM2E_CHILDREN.get(parent_tag, ()) if parent.getparent() is container else ()
        if tag is None and allowed:
            continue  # the reader of the holding element names what it holds
        if tag not in allowed:
            holds = f"holds only {', '.join(f'<pm2e:{t}>' for t in allowed)}" if allowed else "takes no child elements"
            raise ModelError(file, describe(el), f"inside {describe(parent)}, which {holds}")


def read_extension(container: etree._Element, file: str) -> Extension:
    """Read every ``pm2e:`` element directly below ``container`` (a <robot> or <pm2e:extension>)."""
    check_placement(container, file)
    planar, home, description = False, None, ""
    end_effectors: list[EndEffector] = []
    loops: list[Loop] = []
    joints: dict[str, JointRole] = {}
    poses: dict[str, NamedPose] = {}
    listed: dict[str, list] = {tag: [] for tag in LISTED}
    seen_mechanism = False
    for el in container:
        if not isinstance(el.tag, str):
            continue
        if el.prefix == "pm2e" and etree.QName(el).namespace != NS:
            raise ModelError(file, describe(el), f"the pm2e prefix is bound to '{etree.QName(el).namespace}'; "
                             f"the pm2e namespace is {NS}")
        tag = pm2e_tag(el)
        if tag is None:
            continue
        if tag == "mechanism":
            if seen_mechanism:
                raise ModelError(file, describe(el), "only one <pm2e:mechanism> is allowed")
            seen_mechanism = True
            check_attributes(el, {"planar", "home", "description"}, file)
            planar_text = el.get("planar", "false")
            if planar_text not in ("true", "false"):
                raise ModelError(file, describe(el), f"planar='{planar_text}' must be 'true' or 'false'")
            planar = planar_text == "true"
            home = el.get("home")
            description = el.get("description", "")
        elif tag == "end_effector":
            end_effectors.append(_read_end_effector(el, file))
        elif tag == "loop":
            check_attributes(el, {"name", "type", "link", "to"}, file)
            kind = el.get("type", "weld")
            if kind not in LOOP_TYPES:
                raise ModelError(file, describe(el), f"loop type '{kind}' is not one of {LOOP_TYPES}")
            loops.append(Loop(required_attribute(el, "name", file), kind, required_attribute(el, "link", file),
                              required_attribute(el, "to", file), describe(el)))
        elif tag == "joint":
            role = _read_joint_role(el, file)
            if role.name in joints:
                raise ModelError(file, describe(el), f"joint '{role.name}' has two <pm2e:joint> entries")
            joints[role.name] = role
        elif tag == "pose":
            pose = _read_pose(el, file)
            if pose.name in poses:
                raise ModelError(file, describe(el), f"pose '{pose.name}' is defined twice")
            poses[pose.name] = pose
        elif tag in LISTED:
            listed[tag].append(LISTED[tag](el, file))
        else:
            raise ModelError(file, describe(el), f"unknown element <pm2e:{tag}>")
    beams, flexures, compliances, restrictions, couplings, tendons = (listed[tag] for tag in LISTED)
    elements = [e.name for e in beams + flexures + compliances]
    dup = {n for n in elements if elements.count(n) > 1}
    if dup:
        raise ModelError(file, None, f"structural element name(s) {sorted(dup)} used twice")
    for kind, names in (("end-effector", [e.name for e in end_effectors]), ("loop", [lp.name for lp in loops]),
                        ("coupling", [c.name for c in couplings]), ("tendon", [t.name for t in tendons])):
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ModelError(file, None, f"{kind} name(s) {sorted(dup)} used twice")
    if home is not None and home not in poses:
        raise ModelError(file, "<pm2e:mechanism>", f"home pose '{home}' is not a named pose")
    return Extension(planar, home, tuple(end_effectors), tuple(loops), joints, poses, description,
                     tuple(beams), tuple(flexures), tuple(compliances), tuple(restrictions), tuple(couplings),
                     tuple(tendons))


def _positive(el, attr: str, file: str) -> float:
    value = read_float(el, attr, file, required=True)
    if not value > 0:
        raise ModelError(file, describe(el), f"{attr}={value:g} must be positive")
    return value


def _origin(el, file: str) -> tuple[tuple, tuple]:
    children = [c for c in el if isinstance(c.tag, str)]
    origins = [c for c in children if pm2e_tag(c) == "origin"]
    for c in children:
        if pm2e_tag(c) != "origin":
            raise ModelError(file, describe(c), f"only <pm2e:origin> may appear in {describe(el)}")
    if len(origins) > 1:
        raise ModelError(file, describe(el), "give at most one <pm2e:origin>")
    if not origins:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    o = origins[0]
    check_attributes(o, {"xyz", "rpy"}, file)
    return (read_floats(o.get("xyz", "0 0 0"), 3, file, o, "xyz"),
            read_floats(o.get("rpy", "0 0 0"), 3, file, o, "rpy"))


def _moduli(el, file: str) -> tuple[float, float]:
    """E, and G given directly or from Poisson's ratio nu (G = E / (2 + 2 nu))."""
    E = _positive(el, "E", file)
    if (el.get("G") is None) == (el.get("nu") is None):
        raise ModelError(file, describe(el), "give exactly one of G= (shear modulus) or nu= (Poisson's ratio)")
    if el.get("G") is not None:
        return E, _positive(el, "G", file)
    nu = read_float(el, "nu", file, required=True)
    if not -1.0 < nu < 0.5:
        raise ModelError(file, describe(el), f"Poisson's ratio nu={nu:g} must lie in (-1, 0.5)")
    return E, E / (2 + 2 * nu)


def _read_beam(el, file: str) -> Beam:
    check_attributes(el, {"name", "link", "length", "b", "h", "E", "G", "nu", "torsion", "chain"}, file)
    torsion = el.get("torsion", "saint-venant")
    if torsion not in TORSION_RULES:
        raise ModelError(file, describe(el), f"torsion='{torsion}' is not one of {', '.join(TORSION_RULES)}")
    xyz, rpy = _origin(el, file)
    E, G = _moduli(el, file)
    return Beam(required_attribute(el, "name", file), required_attribute(el, "link", file), xyz, rpy,
                _positive(el, "length", file),
                _positive(el, "b", file), _positive(el, "h", file), E, G, torsion, describe(el), el.get("chain"))


def _read_flexure(el, file: str) -> CrossFlexure:
    check_attributes(el, {"name", "joint", "w", "t", "L", "E", "G", "nu"}, file)
    E, G = _moduli(el, file)
    w, t = _positive(el, "w", file), _positive(el, "t", file)
    if w / t <= 0.373:
        raise ModelError(file, describe(el), f"w/t = {w / t:g} gives no positive stiffness in Eq. 3.10 (needs > 0.373)")
    return CrossFlexure(required_attribute(el, "name", file), required_attribute(el, "joint", file), w, t,
                        _positive(el, "L", file),
                        E, G, describe(el))


def _read_compliance(el, file: str) -> ComplianceMatrix:
    check_attributes(el, {"name", "link", "values", "chain"}, file)
    values = read_floats(el.get("values"), 36, file, el, "values")
    C = np.array(values).reshape(6, 6)
    if not np.allclose(C, C.T, rtol=1e-9, atol=1e-12 * np.abs(C).max()):
        raise ModelError(file, describe(el), "the compliance matrix is not symmetric")
    eig = np.linalg.eigvalsh(C)
    if not eig.min() > 0:
        raise ModelError(file, describe(el), f"the compliance matrix is not positive definite "
                         f"(smallest eigenvalue {eig.min():.3g})")
    xyz, rpy = _origin(el, file)
    return ComplianceMatrix(required_attribute(el, "name", file), required_attribute(el, "link", file), xyz, rpy,
                            values, describe(el), el.get("chain"))


def _read_restriction(el, file: str) -> Restriction:
    check_attributes(el, {"chain", "twists"}, file)
    rows = [r for r in required_attribute(el, "twists", file).split(";") if r.strip()]
    twists = tuple(read_floats(r, 6, file, el, "twists") for r in rows)
    for t in twists:
        if not np.linalg.norm(t) > 0:
            raise ModelError(file, describe(el), "a twist of restriction is zero")
    return Restriction(required_attribute(el, "chain", file), twists, describe(el))


def resolve_directions(text: str, planar: bool, file: str | None, where: str | None) -> tuple[str, ...]:
    """The axis labels of ``directions="..."`` (``translations``, ``rotations`` or axis names, e.g.
    ``x y`` or ``rz x y``), in the order of the analysis space; an unknown or repeated word raises."""
    from ..labelled import axes_for, is_rotational
    axes = axes_for(planar)
    words = text.replace(",", " ").split()
    if not words:
        raise ModelError(file, where, "directions='' names no direction (give 'translations', 'rotations' or axes "
                         f"among {' '.join(axes)})")
    chosen: list[str] = []
    for w in words:
        if w in DIRECTION_WORDS:
            new = [a for a in axes if is_rotational(a) == (w == "rotations")]
        elif w in axes:
            new = [w]
        else:
            raise ModelError(file, where, f"direction '{w}' is not one of {', '.join(DIRECTION_WORDS + axes)} "
                             f"(the {'planar' if planar else 'spatial'} analysis space is {' '.join(axes)})")
        for a in new:
            if a in chosen:
                raise ModelError(file, where, f"direction '{a}' is given twice in directions='{text}'")
            chosen.append(a)
    return tuple(a for a in axes if a in chosen)


def _read_end_effector(el, file: str) -> EndEffector:
    check_attributes(el, {"name", "link", "directions"}, file)
    name, link = required_attribute(el, "name", file), required_attribute(el, "link", file)
    reference, reference_world, measurement = (0.0, 0.0, 0.0), None, None
    children = [c for c in el if isinstance(c.tag, str)]
    for child in children:
        if pm2e_tag(child) not in ("reference", "measurement"):
            raise ModelError(file, describe(child), "only <pm2e:reference> and <pm2e:measurement> may appear in "
                             "<pm2e:end_effector>")
    refs = [c for c in children if pm2e_tag(c) == "reference"]
    meas = [c for c in children if pm2e_tag(c) == "measurement"]
    if len(refs) > 1 or len(meas) > 1:
        raise ModelError(file, describe(el), "give at most one <pm2e:reference> and one <pm2e:measurement>")
    if meas:
        check_attributes(meas[0], {"xyz", "rpy"}, file)
        measurement = (read_floats(meas[0].get("xyz", "0 0 0"), 3, file, meas[0], "xyz"),
                       read_floats(meas[0].get("rpy", "0 0 0"), 3, file, meas[0], "rpy"))
    if refs:
        ref = refs[0]
        check_attributes(ref, {"xyz", "world"}, file)
        if (ref.get("xyz") is None) == (ref.get("world") is None):
            raise ModelError(file, describe(ref), "give exactly one of xyz= (on the EE body) or world=")
        if ref.get("xyz") is not None:
            reference = read_floats(ref.get("xyz"), 3, file, ref, "xyz")
        else:
            reference_world = read_floats(ref.get("world"), 3, file, ref, "world")
    directions = el.get("directions")
    if directions is not None and not directions.split():
        raise ModelError(file, describe(el), "directions='' names no direction")
    return EndEffector(name, link, reference, reference_world, describe(el), measurement, directions)


def _read_joint_role(el, file: str) -> JointRole:
    check_attributes(el, {"name", "role", "stiffness", "rest", "seed"}, file)
    name = required_attribute(el, "name", file)
    role = el.get("role")
    if role is None:
        raise ModelError(file, describe(el), f"joint has no role (one of {', '.join(ROLES)})")
    if role not in ROLES:
        raise ModelError(file, describe(el), f"role '{role}' is not one of {', '.join(ROLES)}")
    stiffness, rest = read_float(el, "stiffness", file), read_float(el, "rest", file)
    seed = read_float(el, "seed", file)
    if role in ("zero_stiffness", "locked"):
        if stiffness not in (None, 0.0) or rest is not None:
            raise ModelError(file, describe(el), f"a {role} joint takes no stiffness or rest value")
        stiffness = None
    else:
        # a passive compliant joint may leave its stiffness to a <pm2e:cross_flexure> (checked
        # when the mechanism is built)
        if stiffness is None and role == "actuated":
            raise ModelError(file, describe(el), f"{role} joint needs a stiffness (N/m or N m/rad)")
        if stiffness is not None and stiffness < 0:
            raise ModelError(file, describe(el), f"negative stiffness {stiffness:g}")
        if stiffness == 0:
            raise ModelError(file, describe(el), "stiffness 0: use role=\"zero_stiffness\"")
        if rest is None:
            raise ModelError(file, describe(el), f"{role} joint needs a rest value (m or rad)")
    return JointRole(name, role, stiffness, rest, seed, describe(el))


def _read_coupling(el, file: str) -> Coupling:
    check_attributes(el, {"name", "joint", "to", "polycoef", "joint_ref", "to_ref"}, file)
    name, joint, to = required_attribute(el, "name", file), required_attribute(el, "joint", file), el.get("to")
    if to == joint:
        raise ModelError(file, describe(el), f"joint '{joint}' is coupled to itself")
    polycoef = read_floats(required_attribute(el, "polycoef", file), (1, 5), file, el, "polycoef")
    refs = [read_float(el, a, file) for a in ("joint_ref", "to_ref")]
    if to is None and refs[1] is not None:
        raise ModelError(file, describe(el), "to_ref= without to=")
    return Coupling(name, joint, to, polycoef, describe(el), refs[0] or 0.0, refs[1] or 0.0)


def _read_tendon(el, file: str) -> TendonSpring:
    check_attributes(el, {"name", "stiffness", "rest"}, file)
    name, stiffness = required_attribute(el, "name", file), _positive(el, "stiffness", file)
    terms = []
    for child in el:
        if not isinstance(child.tag, str):
            continue
        if pm2e_tag(child) != "term":
            raise ModelError(file, describe(child), "a <pm2e:tendon> holds <pm2e:term> elements")
        check_attributes(child, {"joint", "coef"}, file)
        joint, coef = required_attribute(child, "joint", file), read_float(child, "coef", file, required=True)
        if any(joint == j for j, _ in terms):
            raise ModelError(file, describe(child), f"joint '{joint}' is given twice in tendon '{name}'")
        if coef == 0:
            raise ModelError(file, describe(child), "coef=0: the joint is not part of the tendon")
        terms.append((joint, coef))
    if not terms:
        raise ModelError(file, describe(el), "a tendon needs at least one <pm2e:term joint=... coef=...>")
    return TendonSpring(name, tuple(terms), stiffness, read_float(el, "rest", file), describe(el))


#: the pm2e elements read into a list each, in the order of :class:`~.extension.Extension`'s fields
LISTED = {"beam": _read_beam, "cross_flexure": _read_flexure, "compliance": _read_compliance,
          "restriction": _read_restriction, "coupling": _read_coupling, "tendon": _read_tendon}


def write_couplings_and_tendons(root: etree._Element, ext: Extension) -> None:
    """Append ``ext``'s couplings and tendon springs to ``root`` as the pm2e elements
    :func:`read_extension` reads back (``pm2e export``)."""
    def text(v) -> str:
        return "0" if float(v) == 0 else repr(float(v))
    for c in ext.couplings:
        attrs = {"name": c.name, "joint": c.joint, "to": c.to, "polycoef": " ".join(text(v) for v in c.polycoef),
                 "joint_ref": text(c.joint_ref) if c.joint_ref else None,
                 "to_ref": text(c.to_ref) if c.to is not None and c.to_ref else None}
        etree.SubElement(root, f"{{{NS}}}coupling", {k: v for k, v in attrs.items() if v is not None})
    for t in ext.tendons:
        attrs = {"name": t.name, "stiffness": text(t.stiffness)}
        if t.rest is not None:
            attrs["rest"] = text(t.rest)
        el = etree.SubElement(root, f"{{{NS}}}tendon", attrs)
        for joint, coef in t.terms:
            etree.SubElement(el, f"{{{NS}}}term", joint=joint, coef=text(coef))


def _read_pose(el, file: str) -> NamedPose:
    check_attributes(el, {"name"}, file)
    name = required_attribute(el, "name", file)
    ee, joints = {}, {}
    for child in el:
        if not isinstance(child.tag, str):
            continue
        tag = pm2e_tag(child)
        if tag == "ee":
            check_attributes(child, {"name", "xyz", "rpy"}, file)
            ee_name = required_attribute(child, "name", file)
            if ee_name in ee:
                raise ModelError(file, describe(child), f"end-effector '{ee_name}' given twice in pose '{name}'")
            xyz = read_floats(child.get("xyz", "0 0 0"), 3, file, child, "xyz")
            rpy = read_floats(child.get("rpy", "0 0 0"), 3, file, child, "rpy")
            ee[ee_name] = (xyz, rpy)
        elif tag == "joint":
            check_attributes(child, {"name", "value"}, file)
            joints[required_attribute(child, "name", file)] = read_float(child, "value", file, required=True)
        else:
            raise ModelError(file, describe(child), "a <pm2e:pose> holds <pm2e:ee> and <pm2e:joint> elements")
    return NamedPose(name, ee, joints, describe(el))


def merge_extensions(base: Extension, extra: Extension, file: str) -> Extension:
    """Add a sidecar's elements to those of the URDF; a name given twice is an error."""
    joints = dict(base.joints)
    for name, role in extra.joints.items():
        if name in joints:
            raise ModelError(file, role.where, f"joint '{name}' already has a role in the URDF")
        joints[name] = role
    poses = dict(base.poses)
    for name, pose in extra.poses.items():
        if name in poses:
            raise ModelError(file, pose.where, f"pose '{name}' is already defined in the URDF")
        poses[name] = pose
    return Extension(
        planar=base.planar or extra.planar,
        home=extra.home or base.home,
        end_effectors=base.end_effectors + extra.end_effectors,
        loops=base.loops + extra.loops,
        joints=joints,
        poses=poses,
        description=extra.description or base.description,
        beams=base.beams + extra.beams,
        flexures=base.flexures + extra.flexures,
        compliances=base.compliances + extra.compliances,
        restrictions=base.restrictions + extra.restrictions,
        couplings=base.couplings + extra.couplings,
        tendons=base.tendons + extra.tendons,
    )
