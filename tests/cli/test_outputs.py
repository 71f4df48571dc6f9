"""What every writing command does with the paths it is given (issue 22, section 1): it never
deletes or replaces a file it did not create. An output that names an input (the model, its
expectation file, the data), another output, a folder that cannot be written, or a report folder
that is not an earlier report of the same command is refused with one line, before any
computation, and the user's files stay byte for byte as they were, with nothing left beside them."""
from __future__ import annotations

import os
import re
import resource
import shutil
import stat
import subprocess
import tempfile
from pathlib import Path

import pytest
from conftest import MODELS, ROOT
from support import COMMAND, Case, as_nobody, assert_one_line, pm2e

from pm2e_pin.files import REPORT_MARKER

GRID = ["--grid", "x=0.17:0.19:2,y=0.14:0.15:2", "--fixed", "rz=0", "--metric", "kmin-trans"]
SWEEP = ["--vary", "leg1_p.stiffness=100:200:2", "--over", "x=0.17:0.19:2", "--fixed", "rz=0", "--metric",
         "kmin-trans"]


@pytest.fixture(scope="module")
def measured(tmp_path_factory) -> Path:
    """Synthetic measurements of Mechanism III (two poses), made once."""
    folder = tmp_path_factory.mktemp("data")
    out = subprocess.run(COMMAND + ["simulate-measurements", MODELS / "mechanism_III.urdf", "--truth", "thesis",
                                    "--poses", "III-a,III-b", "-o", folder / "d.csv"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return folder / "d.csv"


@pytest.fixture
def user(tmp_path, measured, monkeypatch) -> Path:
    """A user's folder, the current one: the models with their expectation files, the data, a folder of
    results (a thesis chapter, raw data), notes, an earlier report holding a file of the user's, and a
    report folder of another command."""
    for name in ("mechanism_I", "mechanism_III"):
        shutil.copy(MODELS / f"{name}.urdf", tmp_path)
        shutil.copy(MODELS / f"{name}.expect.toml", tmp_path)
    (tmp_path / "data").mkdir()
    shutil.copy(measured, tmp_path / "data" / "d.csv")
    (tmp_path / "results" / "raw").mkdir(parents=True)
    (tmp_path / "results" / "thesis_chapter.tex").write_text("\\chapter{Stiffness}\n")
    (tmp_path / "results" / "raw" / "run1.csv").write_text("t,f\n0,1\n")
    (tmp_path / "notes.txt").write_text("do not lose me\n")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / REPORT_MARKER).write_text("# pm2e report folder: pm2e validate\nreport.md\n")
    (tmp_path / "mine" / "report.md").write_text("an earlier report\n")
    (tmp_path / "mine" / "my_notes.md").write_text("the user's own notes, put beside it\n")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / REPORT_MARKER).write_text("# pm2e report folder: pm2e somethingelse\nreport.md\n")
    os.link(tmp_path / "mechanism_I.urdf", tmp_path / "hard_link.urdf")
    (tmp_path / "soft_link.urdf").symlink_to("mechanism_I.urdf")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def snapshot(folder: Path) -> dict:
    """Every entry under ``folder`` (hidden ones too): its kind, permission bits and bytes."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root) / name
            st = p.lstat()
            content = p.read_bytes() if stat.S_ISREG(st.st_mode) else os.readlink(p) if p.is_symlink() else None
            out[str(p.relative_to(folder))] = (stat.S_IFMT(st.st_mode), stat.S_IMODE(st.st_mode), content)
    return out


def _validate(report):
    return ["validate", "mechanism_III.urdf", "data/d.csv", "--report", report]


CASES = [
    # ------------------------------------------------------------------ validate --report
    Case("validate", "a folder of the user's files", lambda t: _validate("results"), 2,
         r"^pm2e: error: results: --report: is a folder that pm2e validate did not write \(it holds no "
         r"\.pm2e-report\); pm2e replaces only its own reports: give a new folder's name for the report$"),
    Case("validate", "an existing file", lambda t: _validate("notes.txt"), 2,
         r"^pm2e: error: notes\.txt: --report: exists and is not a folder: give a new folder's name"),
    Case("validate", "the data folder", lambda t: _validate("data"), 2,
         r"^pm2e: error: data: --report: holds the data file \(data/d\.csv\): give a new folder's name"),
    Case("validate", "the current folder", lambda t: _validate("."), 2,
         r"^pm2e: error: \.: --report: is the current folder or holds it"),
    Case("validate", "the file-system root", lambda t: _validate("/"), 2,
         r"^pm2e: error: /: --report: is the current folder or holds it"),
    Case("validate", "the model's folder", lambda t: ["validate", _model_in(t, "mymodels"), "data/d.csv",
                                                      "--report", "mymodels"], 2,
         r"^pm2e: error: mymodels: --report: holds the model file \(mymodels/mechanism_III\.urdf\)"),
    Case("validate", "a folder holding the current one", lambda t: _validate(t.parent), 2,
         r"--report: is the current folder or holds it"),
    Case("validate", "an earlier report holding a file of the user's", lambda t: _validate("mine"), 2,
         r"^pm2e: error: mine/my_notes\.md: --report: is not a file of the report pm2e validate wrote in this "
         r"folder: move it away, or give a new folder's name for the report$"),
    Case("validate", "a report folder of another command", lambda t: _validate("other"), 2,
         r"^pm2e: error: other: --report: is a report folder of pm2e somethingelse, not of pm2e validate"),
    Case("validate", "a folder in a file", lambda t: _validate("data/d.csv/report"), 2,
         r"^pm2e: error: data/d\.csv/report: --report: 'data/d\.csv' exists and is not a folder"),
    Case("validate", "the data file", lambda t: _validate("data/d.csv"), 2,
         r"^pm2e: error: data/d\.csv: --report: exists and is not a folder"),
    # ------------------------------------------------------------------ map
    Case("map", "--csv MODEL", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv", "mechanism_I.urdf"], 2,
         r"^pm2e: error: mechanism_I\.urdf: --csv: is the model file: an output is never written over a file the "
         r"command reads; give another path$"),
    Case("map", "--out MODEL", lambda t: ["map", "mechanism_I.urdf", *GRID, "--out", "mechanism_I.urdf"], 2,
         r"mechanism_I\.urdf: --out: is the model file"),
    Case("map", "--plot MODEL", lambda t: ["map", "mechanism_I.urdf", *GRID, "--plot", "./mechanism_I.urdf"], 2,
         r"\./mechanism_I\.urdf: --plot: is the model file"),
    Case("map", "--csv the expectation file", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv",
                                                         "mechanism_I.expect.toml"], 2,
         r"mechanism_I\.expect\.toml: --csv: is the model's expectation file"),
    Case("map", "--csv a hard link to the model", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv",
                                                             "hard_link.urdf"], 2,
         r"hard_link\.urdf: --csv: is the model file"),
    Case("map", "--csv a symbolic link to the model", lambda t: ["map", "soft_link.urdf", *GRID, "--csv",
                                                                 "mechanism_I.urdf"], 2,
         r"mechanism_I\.urdf: --csv: is the model file"),
    Case("map", "--csv X --out X", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv", "x.out", "--out",
                                              "x.out"], 2,
         r"^pm2e: error: x\.out: --out and --csv: name the same file: give each output its own path$"),
    Case("map", "--csv X --plot ./X", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv", "x.csv", "--plot",
                                                 "./x.csv"], 2, r"--csv and --plot: name the same file"),
    Case("map", "--csv into a folder that does not exist", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv",
                                                                      "gone/m.csv"], 2,
         r"^pm2e: error: gone/m\.csv: --csv: the directory 'gone' does not exist$"),
    Case("map", "--csv a folder", lambda t: ["map", "mechanism_I.urdf", *GRID, "--csv", "results"], 2,
         r"^pm2e: error: results: --csv: is a directory, not a file$"),
    # ------------------------------------------------------------------ sweep
    Case("sweep", "--csv MODEL", lambda t: ["sweep", "mechanism_I.urdf", *SWEEP, "--csv", "mechanism_I.urdf"], 2,
         r"mechanism_I\.urdf: --csv: is the model file"),
    Case("sweep", "--csv X --out X", lambda t: ["sweep", "mechanism_I.urdf", *SWEEP, "--csv", "s", "--out", "s"], 2,
         r"s: --out and --csv: name the same file"),
    Case("sweep", "--plot into a folder that does not exist", lambda t: ["sweep", "mechanism_I.urdf", *SWEEP,
                                                                         "--plot", "gone/s.png"], 2,
         r"gone/s\.png: --plot: the directory 'gone' does not exist$"),
    # ------------------------------------------------------------------ simulate-measurements
    Case("simulate-measurements", "-o MODEL", lambda t: ["simulate-measurements", "mechanism_III.urdf", "--truth",
                                                         "thesis", "-o", "mechanism_III.urdf"], 2,
         r"^pm2e: error: mechanism_III\.urdf: -o: is the model file"),
    Case("simulate-measurements", "-o the expectation file",
         lambda t: ["simulate-measurements", "mechanism_III.urdf", "--truth", "thesis", "-o",
                    "mechanism_III.expect.toml"], 2, r"mechanism_III\.expect\.toml: -o: is the model's expectation"),
    Case("simulate-measurements", "-o into a folder that does not exist",
         lambda t: ["simulate-measurements", "mechanism_III.urdf", "--truth", "thesis", "-o", "gone/d.csv"], 2,
         r"gone/d\.csv: -o: the directory 'gone' does not exist$"),
    # ------------------------------------------------------------------ reproduce, view, export
    Case("reproduce", "-o a model file it reads", lambda t: ["reproduce", "--models", ".", "-o", "mechanism_I.urdf"],
         2, r"^pm2e: error: mechanism_I\.urdf: -o: is a model file it reads"),
    Case("view", "--html MODEL", lambda t: ["view", "mechanism_I.urdf", "--html", "mechanism_I.urdf"], 2,
         r"mechanism_I\.urdf: --html: is the model file"),
    Case("export", "-o MODEL", lambda t: ["export", "mechanism_I.urdf", "-o", "mechanism_I.urdf"], 2,
         r"mechanism_I\.urdf: -o: is the model file"),
    Case("export", "-o the URDF a sidecar names", lambda t: ["export", _sidecar(t), "-o", "gepetto/robot.urdf"], 2,
         r"gepetto/robot\.urdf: -o: is a file of the model"),
    Case("export", "-o the Gepetto YAML", lambda t: ["export", _sidecar(t), "-o", "gepetto/robot.yaml"], 2,
         r"gepetto/robot\.yaml: -o: is a file of the model"),
    # ------------------------------------------------------------------ check
    Case("check", "--junit-xml MODEL", lambda t: ["check", "mechanism_I.urdf", "--junit-xml", "mechanism_I.urdf"], 2,
         r"^pm2e: error: mechanism_I\.urdf: --junit-xml: is a model file"),
    Case("check", "--junit-xml the expectation file", lambda t: ["check", "mechanism_I.urdf", "--junit-xml",
                                                                 "mechanism_I.expect.toml"], 2,
         r"mechanism_I\.expect\.toml: --junit-xml: is an expectation file"),
    Case("check", "--update drops a pose's table", lambda t: ["check", _with_pose(t, "nosuch"), "--update"], 2,
         r"^pm2e: error: mechanism_I\.expect\.toml: \[pose\.nosuch\]: is not a named pose of mechanism_I\.urdf "
         r"\(named poses: I-a, .*, I-h\): --update would drop its table, so nothing was written \(rename or "
         r"remove the table\)$"),
    Case("check", "--update of two models, the second would drop tables",
         lambda t: ["check", "mechanism_III.urdf", _with_pose(t, "a", "b"), "--update"], 2,
         r"mechanism_I\.expect\.toml: \[pose\.a\], \[pose\.b\]: are not named poses of mechanism_I\.urdf .*: "
         r"--update would drop them, so nothing was written"),
]


def _model_in(t: Path, folder: str) -> str:
    (t / folder).mkdir()
    shutil.copy(MODELS / "mechanism_III.urdf", t / folder)
    return f"{folder}/mechanism_III.urdf"


def _sidecar(t: Path) -> str:
    """The Gepetto model's sidecar with its URDF and YAML in t/gepetto."""
    shutil.copytree(MODELS / "three_rps_gepetto", t / "gepetto")
    text = (MODELS / "three_rps_gepetto.pm2e.xml").read_text().replace('urdf="three_rps_gepetto/', 'urdf="gepetto/')
    (t / "gepetto.pm2e.xml").write_text(text)
    return "gepetto.pm2e.xml"


def _with_pose(t: Path, *names: str) -> str:
    """Mechanism I whose expectation file also has tables of poses the model does not name."""
    with open(t / "mechanism_I.expect.toml", "a") as f:
        f.write("".join(f"\n[pose.{n}]\nmobility = 3\n" for n in names))
    return "mechanism_I.urdf"


def test_the_table_covers_every_writing_command():
    kinds = {c.kind for c in CASES}
    assert kinds == {"validate", "map", "sweep", "simulate-measurements", "reproduce", "view", "export", "check"}
    assert len({(c.kind, c.id) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.kind}: {c.id}")
def test_a_refused_output_changes_nothing(case, user, capfd):
    """One line, exit 2, and every file of the user's byte for byte as it was, nothing added (at the
    file-system root either)."""
    args = case.args(user)  # the case's own files first (a sidecar, an extra pose), then the snapshot
    before, root = snapshot(user), set(os.listdir("/"))
    assert_one_line(Case(case.kind, case.id, lambda t: args, case.status, case.line), user, capfd)
    assert snapshot(user) == before
    assert set(os.listdir("/")) <= root


# ----------------------------------------------------------------------------- what is written, and how


def _run(*args, limit: int | None = None, umask: int | None = None, stdout=subprocess.PIPE):
    """``pm2e ARGS`` in a process of its own, with a file-size limit (bytes) or a umask."""
    def setup():
        if limit is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
        if umask is not None:
            os.umask(umask)
    return subprocess.run(COMMAND + [str(a) for a in args], stdout=stdout, stderr=subprocess.PIPE, text=True,
                          preexec_fn=setup, check=False)


def _leftovers(folder: Path) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith((".pm2e-tmp", ".pm2e-old"))]


def test_a_report_folder_is_replaced_whole_by_the_next_report_with_the_umask_s_permissions(user):
    out = _run(*_validate("rep"), umask=0o027)
    assert out.returncode == 0, out.stderr
    assert "report: rep/ (boxplot.png, report.json, report.md, scatter.png)" in out.stdout
    rep = user / "rep"
    assert stat.S_IMODE(rep.stat().st_mode) == 0o750  # not mkdtemp's 0700
    assert {p.name: stat.S_IMODE(p.stat().st_mode) for p in rep.iterdir()} == \
        {n: 0o640 for n in (REPORT_MARKER, "boxplot.png", "report.json", "report.md", "scatter.png")}
    marker = (rep / REPORT_MARKER).read_text().splitlines()
    assert marker[0] == "# pm2e report folder: pm2e validate"
    assert [n for n in marker if not n.startswith("#")] == ["boxplot.png", "report.json", "report.md", "scatter.png"]
    # an earlier report: its own files replaced, one it no longer writes removed, its permissions kept
    rep.chmod(0o700)
    (rep / REPORT_MARKER).write_text((rep / REPORT_MARKER).read_text() + "old_figure.png\n")
    (rep / "old_figure.png").write_bytes(b"an earlier figure")
    (rep / "report.md").write_text("an earlier report\n")
    out = _run(*_validate("rep/"))
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in rep.iterdir()) == [REPORT_MARKER, "boxplot.png", "report.json", "report.md",
                                                     "scatter.png"]
    assert (rep / "report.md").read_text().startswith("# Validation of mechanism_III")
    assert stat.S_IMODE(rep.stat().st_mode) == 0o700
    assert _leftovers(user) == []


def test_a_report_that_cannot_be_written_names_its_file_and_leaves_nothing(user):
    """A file-size limit below a figure's size: the message names the file in the user's folder (not
    the temporary one), a new report is not there at all, an earlier one is byte for byte as it was."""
    out = _run(*_validate("new"), limit=8192)
    assert out.returncode == 2
    assert re.fullmatch(r"pm2e: error: new/\w+\.png: cannot write it \(File too large\); nothing was written\n",
                        out.stderr), out.stderr
    assert not (user / "new").exists() and _leftovers(user) == []
    assert _run(*_validate("rep")).returncode == 0
    before = snapshot(user)
    out = _run(*_validate("rep"), limit=8192)
    assert out.returncode == 2 and "pm2e-tmp" not in out.stderr
    assert re.fullmatch(r"pm2e: error: rep/\w+\.png: cannot write it \(File too large\); the previous report is "
                        r"unchanged\n", out.stderr), out.stderr
    assert snapshot(user) == before


def test_a_failed_output_says_which_outputs_were_written_before_it(user):
    """--out, --csv, --plot are written in that order; a file-size limit between the sizes of the table
    and the plot (measured here) stops the plot: the message says the other two were written."""
    args = ["map", "mechanism_I.urdf", *GRID, "--out", "m.npz", "--csv", "m.csv", "--plot", "m.png"]
    assert _run(*args).returncode == 0
    sizes = {n: (user / n).stat().st_size for n in ("m.npz", "m.csv", "m.png")}
    if sizes["m.png"] <= max(sizes["m.npz"], sizes["m.csv"]) + 1:
        pytest.skip(f"the plot is not the largest output here: {sizes}")
    for n in sizes:
        (user / n).unlink()
    out = _run(*args, limit=max(sizes["m.npz"], sizes["m.csv"]) + 1)
    assert out.returncode == 2
    assert out.stderr == "pm2e: error: m.png: cannot write the plot (File too large); already written: m.npz, " \
        "m.csv\n"
    assert not (user / "m.png").exists() and _leftovers(user) == []


def test_a_file_size_limit_on_the_standard_output_is_named(user):
    with open(user / "out.json", "w") as f:
        out = _run("check", "mechanism_I.urdf", "--json", limit=1024, stdout=f)
    assert out.returncode == 2 and out.stderr == "pm2e: error: standard output: File too large\n"


def test_outputs_are_checked_before_any_computation(user, capfd, monkeypatch):
    """Each command's computation replaced by one that fails the test: the output is refused first."""
    from pm2e_pin.studies import maps, simulation, sweeps, validation

    def computed(*args, **kwargs):
        raise AssertionError("computed before the outputs were checked")
    for module, name in ((maps, "stiffness_map"), (sweeps, "design_sweep"), (validation, "validate"),
                         (simulation, "simulate")):
        monkeypatch.setattr(module, name, computed)
    for args in (["map", "mechanism_I.urdf", *GRID, "--csv", "gone/m.csv"],
                 ["sweep", "mechanism_I.urdf", *SWEEP, "--csv", "mechanism_I.urdf"],
                 _validate("results"),
                 ["simulate-measurements", "mechanism_III.urdf", "--truth", "thesis", "-o", "mechanism_III.urdf"]):
        code, _, err = pm2e(capfd, *args)
        assert code == 2 and len(err) == 1 and err[0].startswith("pm2e: error: "), (args, err)


def test_an_output_in_a_folder_that_cannot_be_written_is_refused_before_the_map():
    prefix = as_nobody()
    if prefix is None:
        pytest.skip("cannot run a command as a user without write permission here")
    folder = Path(tempfile.mkdtemp(prefix="pm2e-readonly-"))
    try:
        shutil.copy(MODELS / "mechanism_I.urdf", folder)
        folder.chmod(0o555)
        before = snapshot(folder)
        out = subprocess.run(prefix + COMMAND + ["map", str(folder / "mechanism_I.urdf"), *GRID, "--out",
                                                 str(folder / "m.npz")], capture_output=True, text=True, check=False)
        assert out.returncode == 2
        assert out.stderr == f"pm2e: error: {folder}/m.npz: --out: cannot write in the directory '{folder}' " \
            "(Permission denied)\n"
        assert out.stdout == "" and snapshot(folder) == before
    finally:
        folder.chmod(0o755)
        shutil.rmtree(folder)


def test_a_report_makes_its_missing_folders_new_and_removes_them_when_it_fails(tmp_path, monkeypatch, capfd):
    """``--report out/I`` where ``out`` is missing makes it, as ``mkdir -p`` does (the examples'
    commands); a report that fails leaves no folder it made."""
    from pm2e_pin.studies import report as report_module
    shutil.copy(MODELS / "mechanism_III.urdf", tmp_path)
    shutil.copytree(ROOT / "examples" / "validation", tmp_path / "data")
    monkeypatch.chdir(tmp_path)
    code, _, err = pm2e(capfd, "validate", "mechanism_III.urdf", "data/mechanism_III.csv", "--ignore", "rz",
                        "--report", "out/III")
    assert code == 0, err
    assert (tmp_path / "out" / "III" / "report.md").is_file()

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(report_module, "report_json_text", fail)
    code, _, err = pm2e(capfd, "validate", "mechanism_III.urdf", "data/mechanism_III.csv", "--ignore", "rz",
                        "--report", "new/deeper/III")
    assert code == 2, err
    assert not (tmp_path / "new").exists()
