"""The examples in the README and docs/ run as printed."""
from __future__ import annotations

import glob
import io
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import warnings
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from conftest import ROOT
from support import COMMAND, code_blocks, plugin_args

import pm2e_pin
from pm2e_pin.check.expectations import FILE_SETTINGS, LABELLED, SCALARS, parse_expectations, tomllib
from pm2e_pin.model.file_format import example_robot_data_dir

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
def test_readme_python_examples_print_what_they_show(index):
    """Each README example runs and shows what it prints: a print's comment ``... -> TEXT`` is a
    line that print writes (spaces collapsed; ``...`` stands for anything), so the numbers and
    labels the README shows are the package's."""
    code = code_blocks("README.md", "python")[index]
    shown = {n: m.group(1) for n, line in enumerate(code.splitlines(), 1) if (m := re.search(r"#.*?-> (.*)$", line))}
    assert shown, "each README example shows what it prints (a comment '-> ...')"
    printed: dict = {}

    def recording_print(*args, **kw):
        buf = io.StringIO()
        print(*args, **kw, file=buf)
        lines = [" ".join(t.split()) for t in buf.getvalue().splitlines()]
        printed.setdefault(sys._getframe(1).f_lineno, []).extend(lines)  # by the README line that printed

    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with warnings.catch_warnings():  # the README shows the current module paths, not deprecated ones
            warnings.filterwarnings("error", message="pm2e_pin", category=DeprecationWarning)
            exec(compile(code, "README.md", "exec"), {"print": recording_print})
    finally:
        os.chdir(cwd)
    for n, text in shown.items():
        pattern = ".*".join(re.escape(" ".join(part.split())) for part in text.split("..."))
        assert any(re.fullmatch(pattern, line) for line in printed.get(n, [])), (text, printed.get(n))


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
        printed = out.stdout
    # the report holds a passing test case for every model x pose x check that pm2e check finds
    from pm2e_pin.check.checks import check_model
    models = sorted(glob.glob("models/*.urdf", root_dir=tmp_path))
    reports = [check_model(tmp_path / m, label=m) for m in models]
    suites = ET.parse(tmp_path / "pm2e-check.xml").getroot().findall("testsuite")
    assert [s.get("name") for s in suites] == [r.model for r in reports] == models
    for suite, report in zip(suites, reports):
        assert [c.get("name") for c in suite.findall("testcase")] == [o.name for o in report.outcomes]
        assert suite.get("failures") == "0" and report.ok
    # and the pytest plugin runs the same checks as tests (of the models with an expectation file): one per
    # outcome, each passing
    from pm2e_pin.check.checks import MODEL_SUFFIXES, expectation_path
    tested = [f for f in sorted((tmp_path / "models").rglob("*"))
              if f.suffix in MODEL_SUFFIXES and expectation_path(f).is_file()]
    outcomes = [o.status for f in tested for o in check_model(f).outcomes]
    counts = {word: int(n) for n, word in re.findall(r"\b(\d+) (passed|skipped|failed)\b", printed.splitlines()[-1])}
    expected = {"passed": outcomes.count("pass"), "skipped": outcomes.count("skip")}
    assert counts == {k: v for k, v in expected.items() if v}


def test_loading_term_figures_are_what_the_code_measures():
    sys.path.insert(0, str(ROOT / "scripts"))
    import loading_term_figures
    assert loading_term_figures.main(["--check"]) == 0, "run: python scripts/loading_term_figures.py"



# ----------------------------------------------------------------------------- every pm2e command of the docs

DOCS = ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]
# what a command names that the repository does not hold: the file a user would give, or the one the text describes
PLACEHOLDERS = {"path/to/ur10_robot.urdf": f"{example_robot_data_dir()}/ur_description/urdf/ur10_robot.urdf",
                "path/to/panda.urdf": f"{example_robot_data_dir()}/panda_description/urdf/panda.urdf",
                "m.urdf": "models/mechanism_I.urdf", "signed.expect.toml": "models/mechanism_I.expect.toml"}
# the commands that are shown but not run, each with the reason (a test keeps every one in the docs)
NOT_RUN = {
    "pm2e simulate-measurements MODEL --truth VARIANT -o DATA": "a synopsis: MODEL, VARIANT and DATA stand for "
    "the user's (the runnable forms follow it)",
    "pm2e check models/mechanism_I.urdf copy.urdf bad.urdf far.urdf two_ee.urdf": "a transcript of a failing run "
    "(exit 1) on files the text describes and does not ship (tests/check/test_checks.py makes such files)",
}
LIVE = "meshcat viewer: "  # what the live viewer prints once it serves the scene (it then runs until stopped)


def doc_commands() -> list[tuple[str, str]]:
    """(where: FILE:LINE, command) of every ``pm2e ...`` command in a code block of the README and
    docs/*.md, continuation lines joined and comments kept (shlex drops them)."""
    found = []
    for doc in DOCS:
        text = (ROOT / doc).read_text()
        for block in re.finditer(r"```[\w-]*\n(.*?)```", text, re.S):
            number = text.count("\n", 0, block.start(1)) + 1  # of the block's first line in the file
            lines = block.group(1).replace("\\\n", "\\\0").split("\n")  # a continued line stays one line
            transcript = any(line.startswith("$ ") for line in lines)  # then the other lines are output
            for line in lines:
                if not transcript or line.startswith("$ "):
                    for part in re.split(r"&&|;", line.replace("\\\0", " ").removeprefix("$ ")):
                        if part.strip().startswith("pm2e "):
                            found.append((f"{doc}:{number}", part.strip()))
                number += line.count("\\\0") + 1
    return found


COMMANDS = doc_commands()


def _run_in(work, line: str, scheduler: str | None = None) -> subprocess.CompletedProcess:
    """Run a documented command in ``work`` (a copy of models/, examples/, docs/): globs expanded
    there, placeholders replaced, a file that an earlier documented command writes (``-o my.csv``)
    made first."""
    args = []
    for word in shlex.split(line, comments=True)[1:]:
        word = PLACEHOLDERS.get(word, word)
        if scheduler and word.startswith("tcp://127.0.0.1:8786"):
            word = scheduler
        if word in MADE_BY and MADE_BY[word] != line and not (work / word).exists():
            out = _run_in(work, MADE_BY[word])
            assert out.returncode == 0, (MADE_BY[word], out.stderr)
        args += sorted(glob.glob(word, root_dir=work)) or [word]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    if line.startswith("pm2e view ") and "--html" not in line:
        return _run_live_viewer([*COMMAND, *args], work, env)
    return subprocess.run([*COMMAND, *args], cwd=work, env=env, capture_output=True, text=True, timeout=1800)


def _run_live_viewer(command, work, env) -> subprocess.CompletedProcess:
    """The live viewer: started, stopped with SIGTERM (as a service manager does) once it prints its URL."""
    proc = subprocess.Popen(command, cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()
    while first and not first.startswith(LIVE):
        first = proc.stdout.readline()
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=120)
    status = proc.returncode if first.startswith(LIVE) else f"no '{LIVE}' line"
    return subprocess.CompletedProcess(command, status, first + out, err)


RUN = [(where, line) for where, line in COMMANDS if not line.startswith(tuple(NOT_RUN))]
MADE_BY = {line.split(" -o ")[1].split()[0]: line for _, line in RUN if " -o " in line}  # file -> the command


@pytest.fixture(scope="module")
def scheduler():
    """A Dask scheduler for the command that names one (tcp://127.0.0.1:8786 in the text)."""
    import distributed  # in the test extras: a missing one is a failure, not a skip
    from pm2e_pin.studies.scaleout import NO_DASHBOARD
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, protocol="tcp://", host="127.0.0.1",
                                  dashboard_address=None, scheduler_kwargs=NO_DASHBOARD) as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("where, line", RUN, ids=[where for where, _ in RUN])
def test_every_documented_command_runs(where, line, tmp_path, request):
    """Each ``pm2e`` command of the README and docs/ exits 0, run in a copy of the repository's models,
    examples and docs, and of the MJCF test models the README names (what it writes goes there)."""
    for folder in ("models", "examples", "docs", "tests/formats/mjcf"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    address = request.getfixturevalue("scheduler") if "--scheduler" in line else None
    out = _run_in(tmp_path, line, address)
    assert out.returncode == 0, f"{where}: {line}\n{out.stderr[-3000:]}"


def test_the_commands_not_run_are_in_the_docs_and_say_why():
    shown = [c for _, c in COMMANDS]
    for start, reason in NOT_RUN.items():
        assert any(c.startswith(start) for c in shown), start
        assert len(reason) > 20
    assert len(COMMANDS) >= 60 and any(c.startswith("pm2e view ") and "--html" not in c for c in shown)
