"""model/graph.py (Fig. 5.3): the terminal links, legs, internal chains and the two end-effector serial
chains of the bundled PMs and PM2Es, against the bodies and loops each file declares (read with lxml);
and the graphs that are not a PM2E's refused by name."""
from __future__ import annotations

import pytest
from conftest import MODELS
from lxml import etree

import pm2e_pin
from pm2e_pin.errors import ModelError
from pm2e_pin.model.extension import NS
from pm2e_pin.model.graph import mechanism_graph, pm2e_graph


def file_graph(path):
    """Terminal links (the floating joints' children), end-effector links, and every loop as the pair of
    bodies it joins (the loop's link side walked up to its body, its 'to' side fixed on one)."""
    root = etree.parse(str(path)).getroot()
    parent = {j.find("child").get("link"): (j.get("type"), j.find("parent").get("link")) for j in root.iter("joint")}
    (base,) = [link.get("name") for link in root.iter("link") if link.get("name") not in parent]
    terminal = [c for c, (kind, _) in parent.items() if kind == "floating"]

    def body(link):
        while link != base and parent[link][0] != "floating":
            link = parent[link][1]
        return link

    loops = {el.get("name"): (body(el.get("link")), body(el.get("to"))) for el in root.iter(f"{{{NS}}}loop")}
    ees = [el.get("link") for el in root.iter(f"{{{NS}}}end_effector")]
    return base, terminal, ees, loops


@pytest.mark.parametrize("model", ["mechanism_I.urdf", "mechanism_II.urdf", "griffis_duffy_6ups.urdf"])
def test_a_pm_is_the_graph_with_one_end_effector(model):
    base, terminal, ees, loops = file_graph(MODELS / model)
    mech = pm2e_pin.load_mechanism(MODELS / model)
    g = mechanism_graph(mech)
    assert g.terminal_links == tuple(terminal) == tuple(ees) and g.ee2 is None
    assert g.end_effectors == (mech.end_effector.name,)
    assert [c.name for c in g.legs[terminal[0]]] == list(loops)
    assert all(loops[c.name] == (base, terminal[0]) for c in g.legs[terminal[0]])
    assert g.internal == () and g.ee_chains == ()


@pytest.mark.parametrize("model, n_terminal, n_internal", [
    ("mechanism_III.urdf", 4, 4), ("mechanism_IV.urdf", 3, 3), ("pm2e_five_legs.urdf", 5, 5)])
def test_a_pm2e_graph_is_its_files(model, n_terminal, n_internal):
    """Legs: the loops from the base to each terminal link; internal chains: the loops between terminal
    links, ordered around one closed loop through all of them; the two end-effector serial chains go
    from ee1 to ee2 the two ways around it, between them every internal chain once."""
    base, terminal, ees, loops = file_graph(MODELS / model)
    assert len(terminal) == n_terminal
    mech = pm2e_pin.load_mechanism(MODELS / model)
    g = mechanism_graph(mech)
    assert g.ee_links == tuple(ees) and g.end_effectors == tuple(mech.end_effectors)
    assert sorted(g.terminal_links) == sorted(terminal)
    for t in terminal:
        assert sorted(c.name for c in g.legs[t]) == sorted(n for n, ends in loops.items() if ends == (base, t))
    internal = {n for n, (a, b) in loops.items() if base not in (a, b)}
    assert len(internal) == n_internal and {c.name for c in g.internal} == internal
    for a, b in zip(g.internal, g.internal[1:] + g.internal[:1]):  # consecutive chains share a terminal link
        assert {a.start, a.end} & {b.start, b.end}
    names = []
    for k in g.ee_chains:
        at = ees[0]
        for step in k.steps:
            assert step.entry == at and loops[step.chain.name] == (step.chain.start, step.chain.end)
            at = step.exit
            names.append(step.chain.name)
        assert at == ees[1]
        assert k.connectivity == sum(s.chain.connectivity for s in k.steps)
        assert all(g.ee_chain_of(link) is k for link in k.intermediate_links)
    assert sorted(names) == sorted(internal)
    passed = [link for k in g.ee_chains for link in k.intermediate_links]
    assert sorted(passed) == sorted(set(terminal) - set(ees))  # each other terminal link on one of the two


def test_a_pm_is_not_a_pm2e():
    mech = pm2e_pin.load_mechanism(MODELS / "mechanism_I.urdf")
    with pytest.raises(ModelError, match=r"mechanism_I\.urdf: a PM2E has two end-effectors, the model has 1"):
        pm2e_graph(mech)


def test_an_open_internal_loop_is_refused(tmp_path):
    """Mechanism III without its internal chain loop34's closure: the internal chains no longer form a
    loop; the first terminal link left on one internal chain (ee2, loop23's end) is named."""
    path = tmp_path / "open.urdf"
    path.write_text((MODELS / "mechanism_III.urdf").read_text().replace(
        '<pm2e:loop name="loop34" type="planar" link="loop34_tip" to="n4"/>', ""))
    mech = pm2e_pin.load_mechanism(path)  # a tree with closures still: the elastic model analyses it
    assert "loop34" not in [c.name for c in mech.chains]
    with pytest.raises(ModelError) as exc:
        pm2e_graph(mech)
    assert str(exc.value) == (f'{path}: <link name="ee2">: terminal link on 1 internal chains: the internal '
                              "chains must form one closed loop through every terminal link (2 each)")
