"""The examples in the README and docs/ run as printed."""
from __future__ import annotations

import glob
import os
import re
import warnings
import shlex
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from support import code_blocks, plugin_args

import pm2e_pin
from pm2e_pin.check.expectations import FILE_SETTINGS, LABELLED, SCALARS, parse_expectations, tomllib

pytest_plugins = ["pytester"]


def test_model_format_example_is_a_valid_model(tmp_path):
    (xml,) = [b for b in code_blocks("docs/model-format.md", "xml") if "<robot" in b]
    f = tmp_path / "mini_rpr.urdf"
    f.write_text(xml)
    mech = pm2e_pin.load_mechanism(f)
    cfg = pm2e_pin.assemble(mech, "centre")
    K = pm2e_pin.stiffness(mech, cfg, "none").K.values
    assert np.linalg.matrix_rank(K, tol=1e-9 * np.abs(K).max()) == 1  # one spring, as the text says


def test_readme_shows_what_the_main_job_prints():
    """The output block after the set-up commands is the main job's output, line by line (a
    line the README shortens with '...' matches up to there)."""
    text = (ROOT / "README.md").read_text()
    shown = re.search(r"The first prints Eq. 3.28 of the thesis:\n\n```\n(.*?)```", text, re.S).group(1)
    out = subprocess.run([sys.executable, "-m", "pm2e_pin", "stiffness", str(ROOT / "models/mechanism_I.urdf"),
                          "--pose", "I-a"], capture_output=True, text=True, check=True).stdout
    printed = out.splitlines()
    assert len(shown.splitlines()) == len(printed)
    for want, got in zip(shown.splitlines(), printed):
        assert got.startswith(want[:-3]) if want.endswith("...") else got == want, (want, got)


@pytest.mark.parametrize("index", range(len(code_blocks("README.md", "python"))))
def test_readme_python_examples_run(capsys, index):
    code = code_blocks("README.md", "python")[index]
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with warnings.catch_warnings():  # the README shows the current module paths, not deprecated ones
            warnings.filterwarnings("error", message="pm2e_pin", category=DeprecationWarning)
            exec(compile(code, "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out.strip()


def test_ci_checks_guide_documents_every_key_and_its_toml_examples_are_valid():
    blocks = code_blocks("docs/ci-checks.md", "toml")
    assert blocks
    for block in blocks:
        parse_expectations(tomllib.loads(block), "docs/ci-checks.md")
    guide = (ROOT / "docs" / "ci-checks.md").read_text()
    for key in list(FILE_SETTINGS) + list(SCALARS) + [f"`{k}[" for k in LABELLED]:
        assert key in guide, key


def test_ci_checks_guide_fixture_example_runs_as_a_pytest_test(pytester):
    (code,) = code_blocks("docs/ci-checks.md", "python")
    shutil.copytree(ROOT / "models", pytester.path / "models")
    pytester.makeini("[pytest]\n")
    pytester.makepyfile(test_guide=code)
    pytester.runpytest(*plugin_args(), "test_guide.py").assert_outcomes(passed=1)


def test_example_workflow_commands_pass_on_a_copy_of_the_bundled_models(tmp_path):
    workflow = (ROOT / "examples" / "ci" / "github-workflow.yml").read_text()
    runs = [line.split("run:", 1)[1].strip() for line in workflow.splitlines() if line.strip().startswith("run:")]
    assert any(r.startswith("python -m pip install pm2e-pin") for r in runs)
    commands = [shlex.split(r) for r in runs if r.startswith(("pm2e check", "python -m pytest"))]
    assert len(commands) == 2
    shutil.copytree(ROOT / "models", tmp_path / "models")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    for cmd in commands:
        args = [a for arg in cmd[1:] for a in (sorted(glob.glob(arg, root_dir=tmp_path)) or [arg])]
        if cmd[0] == "pm2e":
            args = ["-m", "pm2e_pin", *args]
        else:
            args = args + plugin_args() + ["-p", "no:cacheprovider"]
        out = subprocess.run([sys.executable, *args], cwd=tmp_path, env=env, capture_output=True, text=True)
        assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert (tmp_path / "pm2e-check.xml").is_file()


def test_readme_loads_commands_run(tmp_path):
    """Every command of the README's loads section runs (exit 0) from the repository."""
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Loads: payloads"):]
    block = re.search(r"```bash\n(.*?)```", section, re.S).group(1)
    commands = [line for line in block.splitlines() if line.startswith("pm2e ")]
    assert len(commands) == 5
    for line in commands:
        args = [str(tmp_path / a) if a.endswith(".html") else a for a in shlex.split(line)[1:]]
        out = subprocess.run([sys.executable, "-m", "pm2e_pin", *args], capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 0, (line, out.stderr)


def test_loading_term_figures_are_what_the_code_measures():
    sys.path.insert(0, str(ROOT / "scripts"))
    import loading_term_figures
    assert loading_term_figures.main(["--check"]) == 0, "run: python scripts/loading_term_figures.py"

