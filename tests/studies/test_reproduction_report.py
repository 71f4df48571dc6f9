"""studies/reproduction_report.py: the page of ``pm2e reproduce`` has one summary row and one section per
item, with its status; every computed value it shows is the item's, to the digits shown; the JSON holds
the same items."""
from __future__ import annotations

import copy
import json
import re

import pytest
from conftest import MODELS
from support import markdown_rows

from pm2e_pin.studies import published as P
from pm2e_pin.studies import reproduction as R
from pm2e_pin.studies import reproduction_report as RR


@pytest.fixture(scope="module")
def items():
    return R.reproduce(MODELS)


@pytest.fixture(scope="module")
def sections(items):
    """The page's summary table and the text of each item's section, by item."""
    md = RR.to_markdown(items)
    parts = md.split("\n## ")
    return md, {p.split("\n", 1)[0]: p.split("\n", 1)[1] for p in parts[1:]}


def _shows(shown: str, computed: float) -> bool:
    """``shown`` is ``computed`` to its last digit (half a unit)."""
    decimals = len(shown.split(".")[1]) if "." in shown else 0
    return abs(float(shown) - computed) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9)


def test_one_summary_row_per_item_with_its_status(items, sections):
    md, _ = sections
    rows = markdown_rows(md, "| item | model, pose, options | agreement | status |")
    assert len(rows) == len(items) == 19
    for (link, source, agree, status), i in zip(rows, items):
        assert re.fullmatch(rf"\[{re.escape(i.item)}\]\(#[a-z0-9-]+\)", link)
        assert (source, agree, status) == (i.source, i.agree, i.status)
        assert status in R.STATUSES
    anchors = [re.search(r"\(#(.*)\)", r[0])[1] for r in rows]
    assert len(set(anchors)) == len(anchors)  # each link goes to one section


def test_one_section_per_item_opening_with_its_status(items, sections):
    _, by = sections
    assert list(by)[:len(items)] == [i.item for i in items]
    assert list(by)[len(items):] == ["What had to be decided, and why"]
    for i in items:
        assert by[i.item].lstrip("\n").startswith(f"{i.source}: **{i.status}**, {i.agree}.\n")
        assert i.note in by[i.item]


def test_every_matrix_cell_is_the_items_entry(items, sections):
    _, by = sections
    matrices = [i for i in items if i.layout.get("kind") == "matrix"]
    assert len(matrices) == 10
    for i in matrices:
        entries = {e.name: e for e in i.entries}
        rows = markdown_rows(by[i.item], "| printed / computed |")
        assert [r[0] for r in rows] == [f"**{r}**" for r in i.layout["rows"]]
        for r, cells in zip(i.layout["rows"], rows):
            for c, cell in zip(i.layout["cols"], cells[1:]):
                e = entries[f"K[{r},{c}]"]
                printed, _, rest = cell.partition(" / ")
                shown = rest.split(" **")[0] if rest else printed
                assert printed == e.printed and _shows(shown, e.computed), (i.item, r, c, cell)
                assert cell.endswith("**(documented)**") == (not e.agrees and bool(e.documented))
                assert not cell.endswith("**(differs)**")  # nothing regressed in the bundled models


def test_every_list_and_joint_value_is_the_items_entry(items, sections):
    _, by = sections
    checked = 0
    for i in items:
        kind = i.layout.get("kind")
        listed = i.entries if kind in (None, "list") else [e for e in i.entries if e.printed is None]
        if kind in (None, "list", "matrix") and listed:  # a matrix's entries computed for comparison: a list
            rows = markdown_rows(by[i.item], "| entry | printed | computed | unit | agrees |")
            assert [r[0] for r in rows] == [e.name for e in listed]
            for (name, printed, shown, unit, agrees), e in zip(rows, listed):
                assert printed == (e.printed or "") and unit == e.unit and _shows(shown, e.computed), (i.item, name)
                assert agrees == ("yes" if e.agrees else "documented" if e.documented else
                                  "no" if e.agrees is False else "")
                checked += 1
        elif kind == "joints":
            rows = markdown_rows(by[i.item], "| pose | chain |")
            by_name = {e.name: e for e in i.entries}
            assert len(rows) * len(i.layout["cols"]) == len(i.entries)
            for pose, chain, *cells in rows:
                for c, cell in zip(i.layout["cols"], cells):
                    e = by_name[f"{pose} {chain} {c}"]
                    printed, shown = cell.split(" **")[0].split(" / ")
                    assert printed == e.printed and _shows(shown, e.computed), (i.item, e.name)
                    checked += 1
    # every entry but a matrix's printed ones and Table 5.1's (below)
    assert checked == sum(len(i.entries) for i in items if i.layout.get("kind") != "wrenches") - sum(
        1 for i in items if i.layout.get("kind") == "matrix" for e in i.entries if e.printed is not None) == 174


def test_the_predicted_wrenches_are_the_table_5_1_items(items, sections):
    _, by = sections
    item = next(i for i in items if i.item == "Table 5.1")
    rows = markdown_rows(by[item.item], "| pose | e1.rx |")
    values = [e for e in item.entries if e.printed is None]
    assert len(rows) * 12 == len(values) == 216
    shown = {f"{r[0]} {axis}": cell for r in rows for axis, cell in zip(
        ("e1.rx e1.ry e1.rz e1.x e1.y e1.z e2.rx e2.ry e2.rz e2.x e2.y e2.z").split(), r[1:])}
    for e in values:
        assert _shows(shown[e.name], e.computed), e.name


def test_no_negative_zero_is_shown(sections):
    md, _ = sections
    assert not re.search(r"(?<![\w.])-0(\.0+)?(?![\w.])", md)


def test_the_json_holds_the_same_items(items):
    data = json.loads(json.dumps(RR.to_json(items), allow_nan=False))
    assert [d["item"] for d in data] == [i.item for i in items]
    for d, i in zip(data, items):
        assert (d["status"], d["agree"], d["source"], d["note"]) == (i.status, i.agree, i.source, i.note)
        assert "layout" not in d
        assert [e["name"] for e in d["entries"]] == [e.name for e in i.entries]
        for got, e in zip(d["entries"], i.entries):
            assert got["computed"] == pytest.approx(e.computed, rel=1e-15)
            assert (got["printed"], got["agrees"], got["documented"]) == (e.printed, e.agrees, e.documented)


def test_a_regressed_entry_is_marked_in_its_cell_and_its_row(items):
    """Eq. 3.27's K[x,x] off by 5 %: judged again, the item regresses and the page says where."""
    item = copy.deepcopy(next(i for i in items if i.item == "Eq. 3.27"))
    e = next(e for e in item.entries if e.name == "K[x,x]")
    e.computed *= 1.05
    e.agrees = P.agrees(e.computed, e.printed)
    R.judge(item)
    md = RR.to_markdown([item])
    summary = markdown_rows(md, "| item |")[0][2:]
    assert summary == ["8 of 9 entries to the printed digits; differs: K[x,x]", "regressed"]
    row = next(r for r in markdown_rows(md, "| printed / computed |") if r[0] == "**x**")
    assert row[2] == f"{e.printed} / {e.computed:.0f} **(differs)**"
    assert json.loads(json.dumps(RR.to_json([item])))[0]["status"] == "regressed"
