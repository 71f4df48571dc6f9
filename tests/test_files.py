"""pm2e_pin/files.py: writing a user's files whole, and what cannot be replaced written directly; report
folders built beside and renamed, only ever over an earlier report of the same command."""
from __future__ import annotations

import os
import threading

import pytest

from pm2e_pin import Pm2eError
from pm2e_pin.files import REPORT_MARKER, atomic_directory, check_outputs, write_atomic


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc/self/fd")
def test_a_pipe_named_by_a_path_is_written_directly():
    """bash's process substitution, --csv >(cat): /dev/fd/N names a pipe whose realpath
    ('pipe:[...]') is not a file; the data go into the pipe."""
    r, w = os.pipe()
    got = []
    reader = threading.Thread(target=lambda: got.append(os.read(r, 1 << 16)))
    reader.start()
    try:
        write_atomic(f"/proc/self/fd/{w}", "x,y\n1,2\n", "CSV file")
    finally:
        os.close(w)
    reader.join(5)
    os.close(r)
    assert got == [b"x,y\n1,2\n"]


def test_a_regular_file_is_replaced_whole(tmp_path):
    path = tmp_path / "out.csv"
    path.write_text("old\n")
    write_atomic(path, "new\n")
    assert path.read_text() == "new\n" and [p.name for p in tmp_path.iterdir()] == ["out.csv"]


# ----------------------------------------------------------------------------- report folders and outputs


def _report(folder, names=("a.txt",), command="pm2e test"):
    with atomic_directory(folder, command) as f:
        for n in names:
            f.write(n, f"{n} of this report\n")


def _tree(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir()}


@pytest.mark.parametrize("stop", [KeyboardInterrupt, RuntimeError, OSError])
def test_a_report_stopped_half_way_leaves_the_earlier_one_and_nothing_else(tmp_path, stop):
    rep = tmp_path / "rep"
    _report(rep)
    before = _tree(rep)
    with pytest.raises(Pm2eError if stop is OSError else stop):
        with atomic_directory(rep, "pm2e test") as f:
            f.write("a.txt", "half of a new report")
            raise stop(28, "No space left on device") if stop is OSError else stop()
    assert _tree(rep) == before and sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_a_report_whose_rename_fails_is_put_back_and_named_as_given(tmp_path, monkeypatch):
    rep = tmp_path / "rep"
    _report(rep)
    before = _tree(rep)
    rename = os.rename

    def failing(src, dst):
        if str(src).endswith(".pm2e-tmp"):
            raise OSError(5, "Input/output error", src)
        rename(src, dst)
    monkeypatch.setattr(os, "rename", failing)
    with pytest.raises(Pm2eError) as err:
        _report(rep, ("b.txt",))
    assert str(err.value) == f"{rep}: cannot write the report folder (Input/output error); the previous report " \
        "is unchanged"
    assert _tree(rep) == before and sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_a_report_through_a_symbolic_link_replaces_the_folder_it_names_and_keeps_the_link(tmp_path):
    _report(tmp_path / "real")
    (tmp_path / "link").symlink_to("real")
    _report(tmp_path / "link", ("b.txt",))
    assert (tmp_path / "link").is_symlink() and sorted(_tree(tmp_path / "real")) == [REPORT_MARKER, "b.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_a_report_folder_is_only_ever_one_the_same_command_wrote(tmp_path):
    _report(tmp_path / "rep")
    with pytest.raises(Pm2eError, match=r"rep: is a report folder of pm2e test, not of pm2e other"):
        _report(tmp_path / "rep", command="pm2e other")
    (tmp_path / "rep" / "sub").mkdir()
    with pytest.raises(Pm2eError, match=r"rep/sub: is not a file of the report pm2e test wrote in this folder"):
        _report(tmp_path / "rep")
    (tmp_path / "empty").mkdir()
    with pytest.raises(Pm2eError, match=r"empty: is a folder that pm2e test did not write"):
        _report(tmp_path / "empty")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty", "rep"]


def test_a_marker_names_only_files_of_its_own_folder(tmp_path):
    """A marker that lists '../x' or a path gives no licence to anything outside the folder."""
    (tmp_path / "x").write_text("the user's\n")
    (tmp_path / "rep").mkdir()
    (tmp_path / "rep" / REPORT_MARKER).write_text("# pm2e report folder: pm2e test\n../x\n/etc/passwd\n")
    _report(tmp_path / "rep")
    assert (tmp_path / "x").read_text() == "the user's\n"


def test_outputs_to_a_device_are_never_compared():
    check_outputs([("--csv", "/dev/null"), ("--out", "/dev/null")], [("the model file", "/dev/null")])
    with pytest.raises(Pm2eError, match=r"^x: --csv and --out: name the same file"):
        check_outputs([("--csv", "x"), ("--plot", None), ("--out", "x")])
