"""The synthetic examples, the figures' data and docs/validation.md's numbers are what the code
produces today (scripts/validation_examples.py), and the commands of the examples' README print
the validation of their data."""
from __future__ import annotations

import json
import re
import shlex
import sys

import pytest
from conftest import ROOT
from support import code_blocks, run

import pm2e_pin
from pm2e_pin.studies import measurements as M
from pm2e_pin.studies import report as R
from pm2e_pin.studies import validation as V


def test_examples_and_docs_are_up_to_date():
    sys.path.insert(0, str(ROOT / "scripts"))
    import validation_examples
    assert validation_examples.main(["--check"]) == 0, "run: python scripts/validation_examples.py"
    for png in validation_examples.FIGURES.values():
        assert png.read_bytes()[:4] == b"\x89PNG"


def test_every_example_is_labelled_synthetic():
    files = sorted((ROOT / "examples/validation").glob("*.csv"))
    assert len(files) == 5
    for f in files:
        lines = f.read_text().splitlines()
        assert lines[0] == "# SYNTHETIC DATA - not measured on a prototype."
        records = [line for line in lines if not line.startswith("#")][1:]
        assert records and all('"synthetic: pm2e simulate-measurements' in r for r in records)


NUMBER = re.compile(r"[-+]?\d+(?:\.(\d+))?(?:e[-+]?\d+)?")


def same_printed(printed: str, computed: str) -> None:
    """The same text, each number within one unit of its last printed digit (the two are rounded
    from the same analysis)."""
    assert NUMBER.sub("#", printed) == NUMBER.sub("#", computed)
    for a, b in zip(NUMBER.finditer(printed), NUMBER.finditer(computed)):
        unit = 10.0 ** -len(a.group(1) or "") * (10.0 ** int(a.group(0).split("e")[1]) if "e" in a.group(0) else 1)
        assert abs(float(a.group(0)) - float(b.group(0))) <= unit * 1.000001, (a.group(0), b.group(0))


def same_numbers(a, b) -> None:
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            same_numbers(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            same_numbers(x, y)
    elif isinstance(a, float) and not isinstance(b, bool):
        assert b == pytest.approx(a, rel=1e-9, abs=1e-300)
    else:
        assert a == b


def test_the_readme_commands_print_and_write_the_validation_of_their_data(tmp_path):
    """Each command of the examples' README prints the report :func:`validate` makes of its data with
    its options (models, ignored axes, static), and its report folder holds the same numbers."""
    commands = [shlex.split(line) for block in code_blocks("examples/validation/README.md", "bash")
                for line in block.strip().splitlines()]
    assert len(commands) == 5 and all(c[:2] == ["pm2e", "validate"] for c in commands)
    for args in commands:
        args = [str(tmp_path / a) if a.startswith("out/") else str(ROOT / a) if (ROOT / a).exists() else a
                for a in args[1:]]
        out = run(*args)
        opt = {args[k]: args[k + 1] for k in range(len(args) - 1) if args[k].startswith("--") and args[k] != "--static"}
        mech = pm2e_pin.load_mechanism(args[1])
        data = M.read_measurements(args[2], mech, static="--static" in args)
        ignore = tuple(opt["--ignore"].split(",")) if "--ignore" in opt else ()
        if "--static" in args:
            rep = V.validate_static(mech, data, ignore=ignore)
        else:
            rep = V.validate(mech, data, V.model_names(opt.get("--models")), ignore=ignore)
        lines = out.stdout.splitlines()
        if "--report" in opt:
            assert lines[-1].startswith(f"report: {opt['--report']}")
            lines = lines[:-1]
            same_numbers(rep.as_json(), json.loads((tmp_path / opt["--report"] / "report.json").read_text()))
        same_printed("\n".join(lines), R.report_text(rep).rstrip("\n"))
