"""The examples in the README and docs/ run as printed."""
from __future__ import annotations

import os
import re

import numpy as np
import pytest

import pm2e_pin

from conftest import ROOT


def code_blocks(path, lang):
    return re.findall(rf"```{lang}\n(.*?)```", (ROOT / path).read_text(), re.S)


def test_model_format_example_is_a_valid_model(tmp_path):
    (xml,) = [b for b in code_blocks("docs/model-format.md", "xml") if "<robot" in b]
    f = tmp_path / "mini_rpr.urdf"
    f.write_text(xml)
    mech = pm2e_pin.load_mechanism(f)
    cfg = pm2e_pin.assemble(mech, "centre")
    K = pm2e_pin.stiffness(mech, cfg, "none").K.values
    assert np.linalg.matrix_rank(K, tol=1e-9 * np.abs(K).max()) == 1  # one spring, as the text says


@pytest.mark.parametrize("index", range(len(code_blocks("README.md", "python"))))
def test_readme_python_examples_run(capsys, index):
    code = code_blocks("README.md", "python")[index]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out.strip()
