"""The graph of a mechanism (Sect. 5.2, Fig. 5.3): a PM is the graph with one end-effector.

From the bodies and chains of a mechanism: the terminal links (every body but the base),
the legs (chains from the base to a terminal link), the internal serial chains (chains
between terminal links), which must form one internal closed loop through all terminal
links, and the two end-effector serial chains: the two paths around that loop from the
first end-effector to the second. A mechanism with one end-effector (a PM, or a serial arm) has
one terminal link, its end-effector, every chain a leg to it, and no internal chain.
"""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ModelError
from .mechanism import Mechanism
from .topology import Chain


@dataclass(frozen=True)
class PathStep:
    """An internal chain on an end-effector serial chain, and the way it is traversed."""

    chain: Chain
    forward: bool  # True: from chain.start to chain.end along the path

    @property
    def entry(self) -> str:
        return self.chain.start if self.forward else self.chain.end

    @property
    def exit(self) -> str:
        return self.chain.end if self.forward else self.chain.start


@dataclass(frozen=True)
class EndEffectorChain:
    """An end-effector serial chain: internal chains from EE1 to EE2 (Eq. 5.11)."""

    name: str
    steps: tuple[PathStep, ...]

    @property
    def connectivity(self) -> int:
        return sum(s.chain.connectivity for s in self.steps)

    @property
    def intermediate_links(self) -> list[str]:
        """Terminal links passed between the two end-effectors, in path order."""
        return [s.exit for s in self.steps[:-1]]


@dataclass(frozen=True)
class Pm2eGraph:
    ee1: str  # end-effector names
    ee2: str | None  # None: one end-effector
    ee_links: tuple[str, ...]  # their bodies (terminal links), one or two
    terminal_links: tuple[str, ...]
    legs: dict  # terminal link -> tuple of leg chains
    internal: tuple[Chain, ...]  # around the loop
    ee_chains: tuple[EndEffectorChain, EndEffectorChain]

    @property
    def end_effectors(self) -> tuple[str, ...]:
        return (self.ee1,) if self.ee2 is None else (self.ee1, self.ee2)

    def ee_chain_of(self, link: str) -> EndEffectorChain | None:
        for k in self.ee_chains:
            if link in k.intermediate_links:
                return k
        return None


def mechanism_graph(mech: Mechanism) -> Pm2eGraph:
    """The graph of any mechanism the analysis covers: one end-effector (a PM or a serial arm,
    whose chains all run from the base to it) or two (:func:`pm2e_graph`)."""
    if len(mech.end_effectors) != 1:
        return pm2e_graph(mech)
    mech.check_parallel()
    ee = mech.end_effector
    return Pm2eGraph(ee.name, None, (ee.link,), (ee.link,), {ee.link: tuple(mech.chains)}, (), ())


def pm2e_graph(mech: Mechanism) -> Pm2eGraph:
    """The Fig. 5.3 graph of a PM2E with one internal closed loop, or a ModelError saying why not."""
    files = mech.files
    base = mech.source.tree.root
    ees = list(mech.end_effectors.values())
    if len(ees) != 2:
        raise ModelError(files, None, f"a PM2E has two end-effectors, the model has {len(ees)}")
    links = []
    for ee in ees:
        if ee.link not in mech.bodies:
            raise ModelError(files, ee.where, f"end-effector '{ee.name}' must be a terminal link with its own "
                             "floating joint")
        links.append(ee.link)
    if links[0] == links[1]:
        raise ModelError(files, ees[1].where, f"both end-effectors are on body '{links[0]}'")
    terminal = [b for b in mech.bodies if b != base]
    legs = {t: tuple(c for c in mech.chains if c.start == base and c.end == t) for t in terminal}
    internal = [c for c in mech.chains if base not in (c.start, c.end)]
    for c in mech.chains:
        if c.end_frame is None:
            raise ModelError(files, f"chain '{c.name}'", "a PM2E chain must close on a body with a <pm2e:loop>")
        if c.end == base:
            raise ModelError(files, f"chain '{c.name}'", "a leg must start at the base and end on a terminal link")
    for c in internal:
        if c.pair_dofs:  # Ch. 5's internal loop is of joints; a pair there is not in its M_t
            raise ModelError(files, c.loop.where, f"a {c.loop.kind} closure on internal chain '{c.name}': ball and "
                             "point closures close legs; an internal chain between terminal links must be a weld "
                             "(or planar) closure, with its joints in the chain")
    for t in terminal:
        if not legs[t] and t not in links:
            raise ModelError(files, f'<link name="{t}">', "terminal link without a leg")
    cycle = _single_loop(internal, terminal, files)
    k1, k2 = _paths(cycle, links[0], links[1])
    return Pm2eGraph(ees[0].name, ees[1].name, (links[0], links[1]), tuple(terminal), legs, tuple(cycle),
                     (EndEffectorChain("o1", k1), EndEffectorChain("o2", k2)))


def _single_loop(internal: list[Chain], terminal: list[str], files: str) -> list[Chain]:
    """The internal chains ordered around one closed loop through every terminal link."""
    degree = {t: [c for c in internal if t in (c.start, c.end)] for t in terminal}
    bad = [t for t, cs in degree.items() if len(cs) != 2]
    if bad or not internal:
        t = bad[0] if bad else terminal[0]
        raise ModelError(files, f'<link name="{t}">', f"terminal link on {len(degree[t])} internal chains: the "
                         "internal chains must form one closed loop through every terminal link (2 each)")
    order, at, used = [], terminal[0], set()
    while True:
        nxt = [c for c in degree[at] if c.name not in used]
        if not nxt:
            break
        c = nxt[0]
        used.add(c.name)
        order.append(c)
        at = c.end if c.start == at else c.start
    if len(order) != len(internal):
        missing = sorted({c.name for c in internal} - used)
        raise ModelError(files, f"chain '{missing[0]}'", "the internal chains form more than one closed loop; "
                         "a PM2E has one internal loop")
    return order


def _paths(cycle: list[Chain], ee1: str, ee2: str) -> tuple[tuple[PathStep, ...], tuple[PathStep, ...]]:
    """The two ways around the loop from ee1 to ee2. The first starts with the internal chain
    that comes first in the model file among the two on ee1."""
    steps, at, used = [], ee1, set()
    for _ in cycle:
        c = next(c for c in cycle if c.name not in used and at in (c.start, c.end))
        used.add(c.name)
        steps.append(PathStep(c, c.start == at))
        at = steps[-1].exit
    split = next(i for i, s in enumerate(steps) if s.exit == ee2) + 1
    first = tuple(steps[:split])
    second = tuple(PathStep(s.chain, not s.forward) for s in reversed(steps[split:]))
    return first, second
