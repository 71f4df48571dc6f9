"""Write pm2e model files from Python (used by ``scripts/generate_models.py``).

A small writer for the format of ``docs/model-format.md``: links, joints with their pm2e
role, loop closures, end-effectors and named poses. It writes text only; reading and
checking is :func:`pm2e_pin.load_mechanism`'s job.
"""
from __future__ import annotations

from xml.sax.saxutils import quoteattr

from .model_format import NS


def _v(values) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


class ModelBuilder:
    def __init__(self, name: str, planar: bool = False, description: str = "", home: str | None = None):
        self.name = name
        self.planar = planar
        self.description = description
        self.home = home
        self._links: list[str] = []
        self._joints: list[str] = []
        self._roles: list[str] = []
        self._ext: list[str] = []
        self._poses: list[str] = []
        self._comments: list[str] = []

    def comment(self, text: str) -> "ModelBuilder":
        self._comments.append(text.replace("--", "- -"))
        return self

    def link(self, name: str) -> "ModelBuilder":
        self._links.append(f'  <link name={quoteattr(name)}/>')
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
            lines.append(f'    <limit lower="{limits[0]:.12g}" upper="{limits[1]:.12g}" effort="100" velocity="1"/>')
        lines.append("  </joint>")
        self._joints.append("\n".join(lines))
        if role is not None:
            attrs = f'name={quoteattr(name)} role="{role}"'
            if stiffness is not None:
                attrs += f' stiffness="{stiffness:.12g}"'
            if rest is not None:
                attrs += f' rest="{rest:.12g}"'
            if seed is not None:
                attrs += f' seed="{seed:.12g}"'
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

    def end_effector(self, name: str, link: str, reference=None, reference_world=None) -> "ModelBuilder":
        self._ext.append(f'  <pm2e:end_effector name={quoteattr(name)} link={quoteattr(link)}>')
        if reference_world is not None:
            self._ext.append(f'    <pm2e:reference world="{_v(reference_world)}"/>')
        else:
            self._ext.append(f'    <pm2e:reference xyz="{_v(reference if reference is not None else (0, 0, 0))}"/>')
        self._ext.append("  </pm2e:end_effector>")
        return self

    def pose(self, name: str, ee: dict, joints: dict | None = None) -> "ModelBuilder":
        """``ee``: end-effector name -> (xyz, rpy)."""
        lines = [f"  <pm2e:pose name={quoteattr(name)}>"]
        for ee_name, (xyz, rpy) in ee.items():
            lines.append(f'    <pm2e:ee name={quoteattr(ee_name)} xyz="{_v(xyz)}" rpy="{_v(rpy)}"/>')
        for jname, value in (joints or {}).items():
            lines.append(f'    <pm2e:joint name={quoteattr(jname)} value="{value:.12g}"/>')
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
        body = [mech] + self._links + self._joints + self._ext + self._roles + self._poses
        return "\n".join(head + body + ["</robot>", ""])

    def write(self, path) -> None:
        with open(path, "w", encoding="utf-8") as f:
            f.write(self.to_xml())
