"""``pm2e reproduce``: the published results against the bundled models, and the document made of it."""
from __future__ import annotations

import json
import shutil

import pytest
from conftest import MODELS, ROOT
from support import run

from pm2e_pin.studies import published as P
from pm2e_pin.studies import reproduction as R


@pytest.fixture(scope="module")
def items():
    return R.reproduce(MODELS)


def test_reproduce_exits_0_and_the_document_is_its_markdown_output():
    out = run("reproduce", "--markdown", "--models", MODELS)
    assert out.returncode == 0
    assert (ROOT / "docs/thesis-reproduction.md").read_text() == out.stdout, \
        "regenerate: pm2e reproduce --markdown -o docs/thesis-reproduction.md"


def test_every_item_the_issue_lists_is_there_and_none_regressed(items):
    names = [i.item for i in items]
    wanted = ["Eq. 3.27", "Eq. 3.28", "Eq. 3.29", "Eq. 3.30", "Eq. 4.32", "Eq. 4.33", "Eq. 4.34", "Eq. 4.35",
              "Eq. 6.34", "Eq. 6.35", "App. A.1", "App. B", "Sect. 4.3.1", "Sect. 4.3.2", "Sect. 3.3.1", "Sect. 3.3.2",
              "Sect. 6.4.1", "Sect. 6.4.2", "Table 5.1"]
    assert sorted(names) == sorted(wanted)
    assert {i.item: i.status for i in items if i.status != "reproduced"} == {
        "Eq. 3.29": "documented-difference", "Sect. 3.3.1": "documented-difference",
        "Sect. 3.3.2": "documented-difference", "Sect. 4.3.2": "documented-difference",
        "Sect. 6.4.2": "documented-difference"}
    assert R.finite(items)


def test_the_thresholds_of_sects_3_3_and_6_4_come_out_as_printed(items):
    """Acceptance: 0.0027 N m, 0.117 N (Sect. 3.3.1), 0.0124 N m, 0.058 N (Sect. 3.3.2), 0.145 N
    (Sect. 6.4.1) and 0.050 N (Sect. 6.4.2) from the model files and the resolutions of Eqs.
    3.20-3.21; 6.4.2's 0.0135 N m comes out 0.0133 (its k_phi,min 1.026, not 1.04: documented)."""
    by = {i.item: {e.name: e for e in i.entries} for i in items}
    for item, dm, df in (("Sect. 3.3.1", "0.0027", "0.117"), ("Sect. 3.3.2", "0.0124", "0.058"),
                         ("Sect. 6.4.1", None, "0.145"), ("Sect. 6.4.2", None, "0.050")):
        e = by[item]
        assert e["df_thres"].printed == df and e["df_thres"].agrees, item
        if dm:
            assert e["dm_thres"].printed == dm and e["dm_thres"].agrees, item
    dm = by["Sect. 6.4.2"]["dm_thres"]
    assert dm.printed == "0.0135" and not dm.agrees and round(dm.computed, 4) == 0.0133 and dm.documented


def test_json_contract(items):
    out = run("reproduce", "--json", "--models", MODELS)
    data = json.loads(out.stdout)
    assert isinstance(data, list) and len(data) == len(items)
    for obj in data:
        assert set(obj) == {"item", "source", "entries", "agree", "status", "note"}
        assert obj["status"] in ("reproduced", "documented-difference", "regressed")
        for e in obj["entries"]:
            assert set(e) == {"name", "computed", "unit", "printed", "agrees", "documented"}
            assert isinstance(e["computed"], float)
    eq = next(o for o in data if o["item"] == "Eq. 3.28")
    e = next(e for e in eq["entries"] if e["name"] == "K[x,x]")
    assert e["printed"] == "246" and e["agrees"] and e["unit"] == "N/m"


def test_a_changed_model_regresses_and_exits_1(tmp_path):
    """A spring stiffness off by 5 % in Mechanism I: Eqs. 3.27, 3.28 and App. A.1's neighbours
    regress and the command says so with status 1."""
    models = tmp_path / "models"
    shutil.copytree(MODELS, models)
    f = models / "mechanism_I.urdf"
    text = f.read_text()
    assert text.count('stiffness="114.2"') == 3
    f.write_text(text.replace('stiffness="114.2"', 'stiffness="120"'))
    out = run("reproduce", "--models", models, check=False)
    assert out.returncode == 1
    lines = {line.split("  ")[0]: line for line in out.stdout.splitlines()}
    assert "regressed" in lines["Eq. 3.27"] and "regressed" in lines["Eq. 3.28"]
    assert "reproduced" in lines["App. A.1"]  # the kinematics do not depend on the springs
    assert "regressed" in lines["Sect. 3.3.1"]  # its documented k_phi,min no longer comes out


def test_a_documented_difference_that_no_longer_comes_out_is_a_regression():
    d = P.DocumentedDifference(98.447, 3, "a misprint")
    ok = R.printed_entry("K[y,y]", 98.4471, "N/m", "98.5", d)
    gone = R.printed_entry("K[y,y]", 98.2, "N/m", "98.5", d)
    assert ok.documented and not gone.documented
    assert R.judge(R.Item("x", "s", [ok])).status == "documented-difference"
    assert R.judge(R.Item("x", "s", [ok, gone])).status == "regressed"
    assert R.judge(R.Item("x", "s", [R.printed_entry("a", 246.04, "N/m", "246")])).status == "reproduced"


@pytest.mark.parametrize("value, text, ok", [(110.5, "111", True), (110.5, "110", True), (110.51, "110", False),
                                              (194.1, "1.9e2", True), (196, "1.9e2", False), (0.1755, "0.18", True),
                                              (0.1755, "0.180", False), (-0.4, "0", True), (-0.6, "0", False)])
def test_agreement_to_the_printed_digits(value, text, ok):
    assert P.agrees(value, text) is ok


def test_a_printed_zero_in_a_matrix_is_read_to_the_matrix_precision():
    """Eq. 3.29 prints 0 beside 0.88: the zero means |K| < 0.005, not < 0.5."""
    assert P.finest_decimals(P.matrix("Eq. 3.29").rows) == 2
    assert P.agrees(0.004, "0", 2) and not P.agrees(0.006, "0", 2) and P.agrees(0.006, "0")


def test_output_file_is_written_whole(tmp_path):
    target = tmp_path / "repro.md"
    run("reproduce", "--markdown", "--models", MODELS, "-o", target)
    assert target.read_text() == (ROOT / "docs/thesis-reproduction.md").read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["repro.md"]  # no temporary file left behind


def test_without_the_models_it_says_where_it_looked(tmp_path):
    out = run("reproduce", "--models", tmp_path / "nowhere", check=False)
    assert out.returncode == 2 and out.stderr.count("\n") == 1
    assert "the bundled model files are not there" in out.stderr
