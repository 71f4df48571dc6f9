"""``pm2e export MODEL -o FILE``: the pm2e URDF form of any mechanism (MJCF, Gepetto, xacro, Drake,
a sidecar with its URDF, or options given on the command line), so that a user can move to the
native format. FILE is written whole or not at all (pm2e_pin.files.write_atomic), never over the model's files."""
from __future__ import annotations

from lxml import etree

from ..files import write_atomic
from ..model.extension_xml import write_couplings_and_tendons
from ..model.extension import NS
from ..model.mechanism import Mechanism
from .common import check_output_paths, load_model, model_args


def _n(v) -> str:
    return "0" if float(v) == 0 else repr(float(v))


def _v(values) -> str:
    return " ".join(_n(v) for v in values)


def _el(parent, tag: str, **attrs):
    return etree.SubElement(parent, f"{{{NS}}}{tag}", {k: str(v) for k, v in attrs.items() if v is not None})


def export_text(mech: Mechanism) -> str:
    """The mechanism as one pm2e URDF: its tree and every pm2e element that describes it."""
    source = mech.source
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=False)
    tree = etree.fromstring(source.urdf_xml.encode(), parser)
    root = etree.Element("robot", {k: v for k, v in tree.attrib.items()}, nsmap={"pm2e": NS})
    root.append(etree.Comment(f" Exported by pm2e export from {mech.files}. "))
    for line in source.imported:
        root.append(etree.Comment(" imported: " + line.replace("--", "- -") + " "))
    ext = source.extension
    _el(root, "mechanism", planar="true" if ext.planar else "false", home=mech.home_pose,
        description=ext.description or None)
    for child in tree:
        if isinstance(child.tag, str) and etree.QName(child).namespace == NS:
            continue
        root.append(child)
    for ee in mech.end_effectors.values():
        directions = " ".join(mech.directions[ee.name]) if ee.name in mech.directions else None
        e = _el(root, "end_effector", name=ee.name, link=ee.link, directions=directions)
        if ee.reference_world is not None:
            _el(e, "reference", world=_v(ee.reference_world))
        else:
            _el(e, "reference", xyz=_v(ee.reference))
        if ee.measurement is not None:
            _el(e, "measurement", xyz=_v(ee.measurement[0]), rpy=_v(ee.measurement[1]))
    for lp in ext.loops:
        _el(root, "loop", name=lp.name, type=lp.kind, link=lp.link, to=lp.to)
    flexure_joints = {f.joint for f in ext.flexures}
    joints = [j for c in mech.chains for j in c.joints] if mech.has_legs else [j for j in mech.joints if j.role]
    for j in joints:
        r = j.role
        stiffness = None if (not r.elastic or j.name in flexure_joints) else _n(r.stiffness)
        _el(root, "joint", name=j.name, role=r.role, stiffness=stiffness,
            rest=_n(r.rest) if r.elastic and r.rest is not None else None,
            seed=_n(r.seed) if r.seed is not None else None)
    for spec in ext.beams:
        b = _el(root, "beam", name=spec.name, link=spec.link, chain=spec.chain, length=_n(spec.length), b=_n(spec.b),
                h=_n(spec.h), E=_n(spec.E), G=_n(spec.G), torsion=spec.torsion)
        _el(b, "origin", xyz=_v(spec.xyz), rpy=_v(spec.rpy))
    for spec in ext.flexures:
        _el(root, "cross_flexure", name=spec.name, joint=spec.joint, w=_n(spec.w), t=_n(spec.t), L=_n(spec.L),
            E=_n(spec.E), G=_n(spec.G))
    for spec in ext.compliances:
        c = _el(root, "compliance", name=spec.name, link=spec.link, chain=spec.chain, values=_v(spec.matrix))
        _el(c, "origin", xyz=_v(spec.xyz), rpy=_v(spec.rpy))
    for spec in ext.restrictions:
        _el(root, "restriction", chain=spec.chain, twists="; ".join(_v(t) for t in spec.twists))
    write_couplings_and_tendons(root, ext)
    for pose in ext.poses.values():
        p = _el(root, "pose", name=pose.name)
        for name, (xyz, rpy) in pose.ee.items():
            _el(p, "ee", name=name, xyz=_v(xyz), rpy=_v(rpy))
        for name, value in pose.joints.items():
            _el(p, "joint", name=name, value=_n(value))
    etree.indent(root, space="  ")
    return '<?xml version="1.0"?>\n' + etree.tostring(root, encoding="unicode") + "\n"


def run(args) -> int:
    mech = load_model(args)
    check_output_paths(args, mech)
    write_atomic(args.output, export_text(mech), "URDF")
    print(f"wrote {args.output} (the pm2e URDF form of {mech.files})")
    return 0


def add_parser(sub) -> None:
    p = sub.add_parser("export", help="write the pm2e URDF form of any model (MJCF, Gepetto, xacro, a sidecar)")
    model_args(p)
    p.add_argument("-o", "--output", required=True, metavar="FILE", help="the pm2e URDF to write")
    p.set_defaults(func=run)
