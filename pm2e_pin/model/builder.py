"""Write pm2e model files from Python (used by ``scripts/generate_models.py``).

A small writer for the format of ``docs/model-format.md``: links, joints with their pm2e
role, loop closures, end-effectors and named poses. It writes text only; reading and
checking is :func:`pm2e_pin.load_mechanism`'s job.
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

from .extension import NS


def _n(value) -> str:
    """The shortest text that reads back as the same float (no rounding in model files)."""
    v = float(value)
    return "0" if v == 0 else repr(v)


def _v(values) -> str:
    return " ".join(_n(v) for v in values)


class ModelBuilder:
    def __init__(self, name: str, planar: bool = False, description: str = "", home: str | None = None):
        self.name = name
        self.planar = planar
        self.description = description
        self.home = home
        self._links: list[str] = []
        self._inertials: dict[str, str] = {}
        self._joints: list[str] = []
        self._roles: list[str] = []
        self._ext: list[str] = []
        self._poses: list[str] = []
        self._comments: list[str] = []

    def comment(self, text: str) -> "ModelBuilder":
        self._comments.append(text.replace("--", "- -"))
        return self

    def link(self, name: str) -> "ModelBuilder":
        self._links.append(name)
        return self

    def inertial(self, link: str, mass: float, com=(0, 0, 0), inertia=(0, 0, 0)) -> "ModelBuilder":
        """The URDF <inertial> of ``link``: mass (kg), centre of mass in the link frame (m) and the
        principal moments ``ixx iyy izz`` about it (kg m^2), axes those of the link frame."""
        ixx, iyy, izz = inertia
        self._inertials[link] = (f'<inertial><origin xyz="{_v(com)}" rpy="0 0 0"/><mass value="{_n(mass)}"/>'
                                 f'<inertia ixx="{_n(ixx)}" ixy="0" ixz="0" iyy="{_n(iyy)}" iyz="0" izz="{_n(izz)}"/>'
                                 '</inertial>')
        return self

    def joint(self, name: str, kind: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0),
              axis=None, limits=None, role: str | None = None, stiffness: float | None = None,
              rest: float | None = None, seed: float | None = None) -> "ModelBuilder":
        """A URDF joint (its child link is created) and, with ``role``, its pm2e role."""
        self.link(child)
        lines = [f'  <joint name={quoteattr(name)} type="{kind}">',
                 f'    <parent link={quoteattr(parent)}/>', f'    <child link={quoteattr(child)}/>',
                 f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>']
        if axis is not None:
            lines.append(f'    <axis xyz="{_v(axis)}"/>')
        if limits is not None:
            lines.append(f'    <limit lower="{_n(limits[0])}" upper="{_n(limits[1])}" effort="100" velocity="1"/>')
        lines.append("  </joint>")
        self._joints.append("\n".join(lines))
        if role is not None:
            attrs = f'name={quoteattr(name)} role="{role}"'
            if stiffness is not None:
                attrs += f' stiffness="{_n(stiffness)}"'
            if rest is not None:
                attrs += f' rest="{_n(rest)}"'
            if seed is not None:
                attrs += f' seed="{_n(seed)}"'
            self._roles.append(f"  <pm2e:joint {attrs}/>")
        return self

    def fixed(self, name: str, parent: str, child: str, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> "ModelBuilder":
        return self.joint(name, "fixed", parent, child, xyz, rpy)

    def floating(self, name: str, parent: str, child: str) -> "ModelBuilder":
        return self.joint(name, "floating", parent, child)

    def loop(self, name: str, link: str, to: str, kind: str = "weld") -> "ModelBuilder":
        self._ext.append(f'  <pm2e:loop name={quoteattr(name)} type="{kind}" '
                         f'link={quoteattr(link)} to={quoteattr(to)}/>')
        return self

    def end_effector(self, name: str, link: str, reference=None, reference_world=None,
                     measurement=None, directions: str | None = None) -> "ModelBuilder":
        """An end-effector; ``measurement``: xyz of its measurement frame in the EE link frame;
        ``directions``: the directions it has (``translations``, or axes such as ``x y``)."""
        declared = f" directions={quoteattr(directions)}" if directions else ""
        self._ext.append(f'  <pm2e:end_effector name={quoteattr(name)} link={quoteattr(link)}{declared}>')
        if reference_world is not None:
            self._ext.append(f'    <pm2e:reference world="{_v(reference_world)}"/>')
        else:
            self._ext.append(f'    <pm2e:reference xyz="{_v(reference if reference is not None else (0, 0, 0))}"/>')
        if measurement is not None:
            self._ext.append(f'    <pm2e:measurement xyz="{_v(measurement)}"/>')
        self._ext.append("  </pm2e:end_effector>")
        return self

    def beam(self, name: str, link: str, length: float, b: float, h: float, E: float, G: float | None = None,
             nu: float | None = None, torsion: str = "saint-venant", xyz=(0, 0, 0), rpy=(0, 0, 0),
             chain: str | None = None) -> "ModelBuilder":
        """A rectangular beam (Eq. 3.12) whose compliance frame is at ``xyz, rpy`` on ``link``."""
        moduli = f'E="{_n(E)}" ' + (f'G="{_n(G)}"' if G is not None else f'nu="{_n(nu)}"')
        on_chain = f" chain={quoteattr(chain)}" if chain else ""
        self._ext.append(f'  <pm2e:beam name={quoteattr(name)} link={quoteattr(link)}{on_chain} length="{_n(length)}" '
                         f'b="{_n(b)}" h="{_n(h)}" {moduli} torsion="{torsion}">')
        self._ext.append(f'    <pm2e:origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        self._ext.append("  </pm2e:beam>")
        return self

    def cross_flexure(self, name: str, joint: str, w: float, t: float, L: float, E: float,
                      G: float | None = None, nu: float | None = None) -> "ModelBuilder":
        """A Trease cross flexure realising ``joint`` (Eqs. 3.10, 3.13)."""
        moduli = f'E="{_n(E)}" ' + (f'G="{_n(G)}"' if G is not None else f'nu="{_n(nu)}"')
        self._ext.append(f'  <pm2e:cross_flexure name={quoteattr(name)} joint={quoteattr(joint)} '
                         f'w="{_n(w)}" t="{_n(t)}" L="{_n(L)}" {moduli}/>')
        return self

    def compliance(self, name: str, link: str, matrix, xyz=(0, 0, 0), rpy=(0, 0, 0)) -> "ModelBuilder":
        """An explicit 6x6 compliance (thesis order, SI) in a frame on ``link``."""
        values = " ".join(_n(v) for row in matrix for v in row)
        self._ext.append(f'  <pm2e:compliance name={quoteattr(name)} link={quoteattr(link)} values="{values}">')
        self._ext.append(f'    <pm2e:origin xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        self._ext.append("  </pm2e:compliance>")
        return self

    def restriction(self, chain: str, twists) -> "ModelBuilder":
        """Twists of restriction of ``chain`` (thesis order, at the reference point, EE axes)."""
        text = "; ".join(_v(t) for t in twists)
        self._ext.append(f'  <pm2e:restriction chain={quoteattr(chain)} twists="{text}"/>')
        return self

    def pose(self, name: str, ee: dict, joints: dict | None = None) -> "ModelBuilder":
        """``ee``: end-effector name -> (xyz, rpy)."""
        lines = [f"  <pm2e:pose name={quoteattr(name)}>"]
        for ee_name, (xyz, rpy) in ee.items():
            lines.append(f'    <pm2e:ee name={quoteattr(ee_name)} xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        for jname, value in (joints or {}).items():
            lines.append(f'    <pm2e:joint name={quoteattr(jname)} value="{_n(value)}"/>')
        lines.append("  </pm2e:pose>")
        self._poses.append("\n".join(lines))
        return self

    def to_xml(self) -> str:
        mech = f'  <pm2e:mechanism planar="{"true" if self.planar else "false"}"'
        if self.home:
            mech += f" home={quoteattr(self.home)}"
        if self.description:
            mech += f" description={quoteattr(self.description)}"
        mech += "/>"
        head = ['<?xml version="1.0"?>']
        head += [f"<!-- {c} -->" for c in self._comments]
        head.append(f'<robot name={quoteattr(self.name)} xmlns:pm2e="{NS}">')
        links = [f"  <link name={quoteattr(n)}>{self._inertials[n]}</link>" if n in self._inertials
                 else f"  <link name={quoteattr(n)}/>" for n in self._links]
        body = [mech] + links + self._joints + self._ext + self._roles + self._poses
        return "\n".join(head + body + ["</robot>", ""])

    def write(self, path) -> None:
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_xml())
