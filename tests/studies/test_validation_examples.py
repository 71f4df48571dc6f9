"""The synthetic examples, the figures' data and docs/validation.md's numbers are what the code
produces today (scripts/validation_examples.py), and the commands of the examples' README run."""
from __future__ import annotations

import shlex
import sys

from conftest import ROOT
from support import code_blocks, run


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


def test_the_readme_commands_run(tmp_path):
    for block in code_blocks("examples/validation/README.md", "bash"):
        for line in block.strip().splitlines():
            args = shlex.split(line)
            assert args[0] == "pm2e"
            args = [str(tmp_path / a) if a.startswith("out/") else str(ROOT / a) if (ROOT / a).exists() else a
                    for a in args[1:]]
            out = run(*args)
            assert "normalised errors" in out.stdout
