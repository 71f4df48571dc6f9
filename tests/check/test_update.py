"""``pm2e check --update`` never loses a signed-off file: atomic writes (pm2e_pin.files), kills,
full disks and file-size limits, and a pose that fails during an update."""
from __future__ import annotations

import os
import random
import resource
import shutil
import signal
import stat
import subprocess
import time
from concurrent.futures import ThreadPoolExecutor

import pytest
from conftest import MODELS
from support import COMMAND

from pm2e_pin import Pm2eError
from pm2e_pin.check.checks import check_model, expectation_path
from pm2e_pin.check.summary import summary_lines
from pm2e_pin.check.expectations import tomllib
from pm2e_pin.check.expectations import read_expectations
from pm2e_pin.files import quiet_stderr, write_atomic

# ----------------------------------------------------------------------------- write_atomic


def test_write_atomic_replaces_the_file_and_keeps_its_permissions(tmp_path):
    f = tmp_path / "a.toml"
    f.write_text("old\n")
    f.chmod(0o640)
    write_atomic(f, "new\n")
    assert f.read_text() == "new\n" and stat.S_IMODE(f.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml"]  # no temporary file left


def test_write_atomic_follows_a_symbolic_link_and_keeps_it(tmp_path):
    real = tmp_path / "real.toml"
    real.write_text("old\n")
    link = tmp_path / "link.toml"
    link.symlink_to(real)
    write_atomic(link, "new\n")
    assert link.is_symlink() and real.read_text() == "new\n"


@pytest.mark.parametrize("stage", ["write", "fsync", "replace"])
def test_a_failure_while_writing_leaves_the_old_file_byte_identical(tmp_path, monkeypatch, stage):
    f = tmp_path / "a.toml"
    old = b"# signed off\nrtol = 1e-6\n"
    f.write_bytes(old)

    def fail(*args, **kwargs):
        raise OSError(28, "No space left on device")
    if stage == "write":
        monkeypatch.setattr(os, "fdopen", lambda fd, mode: _FailingFile(fd))
    else:
        monkeypatch.setattr(os, stage, fail)
    with pytest.raises(Pm2eError, match=r"a\.toml: cannot write the file \(No space left on device\); the old "
                                        r"file is unchanged$"):
        write_atomic(f, "new = 1\n" * 1000)
    assert f.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.toml"]


class _FailingFile:
    """A file object whose write fails half-way, as on a full disk."""

    def __init__(self, fd):
        self.fd = fd

    def __enter__(self):
        self.f = open(self.fd, "wb")
        return self

    def __exit__(self, *exc):
        self.f.close()

    def write(self, data):
        self.f.write(data[:len(data) // 2])
        self.f.flush()
        raise OSError(28, "No space left on device")


def test_write_atomic_never_replaces_a_device_and_refuses_a_directory(tmp_path):
    write_atomic("/dev/null", "x")  # written in place: /dev/null must stay the device it is
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(Pm2eError, match="it is a directory"):
        write_atomic(tmp_path, "x")
    with pytest.raises(Pm2eError, match="the directory '.*missing' does not exist"):
        write_atomic(tmp_path / "missing" / "a.toml", "x")
    with pytest.raises(Pm2eError, match=r"/dev/full: cannot write the file \(No space left on device\)"):
        write_atomic("/dev/full", "x")


def test_quiet_stderr_keeps_c_level_output_off_the_console_and_returns_it(capfd):
    with quiet_stderr() as noise:
        os.write(2, b"Error:   urdfdom says something\n")
    assert noise == ["Error:   urdfdom says something\n"]
    os.write(2, b"after\n")  # descriptor 2 is back
    assert capfd.readouterr().err == "after\n"


# ----------------------------------------------------------------------------- pm2e check --update

MODEL = "griffis_duffy_3rpr"  # one pose: a run of `pm2e check --update` takes about a second


def _old_file(folder) -> bytes:
    """The model and an expectation file that --update will change (one value moved, a comment)."""
    shutil.copy(MODELS / f"{MODEL}.urdf", folder / f"{MODEL}.urdf")
    text = (MODELS / f"{MODEL}.expect.toml").read_text()
    lines = text.splitlines(keepends=True)
    i = next(k for k, line in enumerate(lines) if line.startswith('"K['))
    key = lines[i].split("=")[0]
    lines[i] = f"{key}= 12345.0\n"
    return ("# a comment --update does not keep\n" + "".join(lines)).encode()


def _update(folder, **popen):
    return subprocess.Popen(COMMAND + ["check", str(folder / f"{MODEL}.urdf"), "--update"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, **popen)


def _kill_at(folder, old: bytes, delay: float | None) -> tuple[bytes, bool]:
    """Run --update on ``old`` and SIGKILL it after ``delay`` s, or (None) as soon as its
    temporary file appears; returns the file's bytes afterwards and whether the kill came while
    the temporary file existed."""
    target = folder / f"{MODEL}.expect.toml"
    target.write_bytes(old)
    for leftover in folder.glob("*.pm2e-tmp"):
        leftover.unlink()
    p = _update(folder)
    in_window = False
    if delay is None:
        deadline = time.monotonic() + 30
        while p.poll() is None and time.monotonic() < deadline:
            if any(name.endswith(".pm2e-tmp") for name in os.listdir(folder)):
                in_window = True
                break
    else:
        time.sleep(delay)
    p.send_signal(signal.SIGKILL)
    p.communicate()
    return target.read_bytes(), in_window


def test_sigkill_at_random_moments_leaves_the_old_file_or_the_complete_new_one(tmp_path):
    """20 runs of `pm2e check --update` killed with SIGKILL: half at random moments over the run,
    half as soon as the temporary file appears (in the middle of the write). The expectation
    file is always the old bytes or the complete new file, never anything else."""
    reference = tmp_path / "reference"
    reference.mkdir()
    old = _old_file(reference)
    (reference / f"{MODEL}.expect.toml").write_bytes(old)
    t0 = time.monotonic()
    assert _update(reference).wait() == 0
    duration = time.monotonic() - t0
    new = (reference / f"{MODEL}.expect.toml").read_bytes()
    assert new != old and len(read_expectations(reference / f"{MODEL}.expect.toml").poses) == 1
    rng = random.Random(9)
    plans = [rng.uniform(0.4, 1.3) * duration if k % 2 == 0 else None for k in range(20)]
    folders = []
    for k in range(2):
        folder = tmp_path / f"run{k}"
        folder.mkdir()
        _old_file(folder)
        folders.append(folder)
    with ThreadPoolExecutor(2) as pool:
        results = list(pool.map(lambda kp: _kill_at(folders[kp[0] % 2], old, kp[1]), enumerate(plans)))
    outcomes = []
    for (after, _), plan in zip(results, plans):
        assert after in (old, new), f"killed at {plan}: the file is neither the old nor the new one"
        outcomes.append("old" if after == old else "new")
    print(f"after SIGKILL: {outcomes.count('old')} old, {outcomes.count('new')} new; "
          f"{sum(w for _, w in results)} kills while the temporary file existed")


def test_a_file_size_limit_leaves_the_old_file_intact_and_says_so(tmp_path):
    """RLIMIT_FSIZE of 4 KB (the new file is larger): the write fails, the old file is byte-identical."""
    shutil.copy(MODELS / "mechanism_I.urdf", tmp_path)
    target = tmp_path / "mechanism_I.expect.toml"
    old = b"[pose.I-a]\nmobility = 3\n"
    target.write_bytes(old)

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))
    out = subprocess.run(COMMAND + ["check", str(tmp_path / "mechanism_I.urdf"), "--update"], capture_output=True,
                         text=True, preexec_fn=limit, check=False)
    assert out.returncode == 1 and out.stderr == ""
    assert target.read_bytes() == old
    fail = [line for line in out.stdout.splitlines() if line.startswith("FAIL")]
    assert fail == [(f"FAIL  {tmp_path / 'mechanism_I.urdf'}: expectation file: {target}: cannot write the "
                     "expectation file (File too large); the old file is unchanged")]
    assert not list(tmp_path.glob("*.pm2e-tmp"))


SIGNED = """loading = "thesis"
rtol = 1e-6

[pose.I-a]
mobility = 3

[pose.far]
loading = "exact"
rtol = 0.01
min_translational_stiffness = { min = 150.0 }
"K[x,x]" = { value = 250.123456789012345, atol = 1e-3 }
"wrench[y]" = 0.2100529388
"""


def test_a_pose_that_fails_during_an_update_keeps_its_table_and_the_update_fails(tmp_path, capsys):
    """A model change puts pose 'far' out of reach: --update rewrites I-a, keeps far's table
    exactly as it was (signed-off bound, own settings and tolerances, every digit) and exits 1."""
    text = (MODELS / "mechanism_I.urdf").read_text()
    model = tmp_path / "mechanism_I.urdf"
    far = '  <pm2e:pose name="far">\n    <pm2e:ee name="ee" xyz="0.6 0.147 0" rpy="0 0 0"/>\n  </pm2e:pose>\n'
    model.write_text(text.replace("</robot>", far + "</robot>"))
    expectation_path(model).write_text(SIGNED)
    report = check_model(model, update=True)
    assert not report.ok and report.kept == ["far"]
    doc = tomllib.loads(expectation_path(model).read_text())
    assert doc["pose"]["far"] == tomllib.loads(SIGNED)["pose"]["far"]
    assert doc["pose"]["far"]["K[x,x]"]["value"] == 250.123456789012345
    assert len(doc["pose"]["I-a"]) > 10  # I-a was signed off anew
    lines = summary_lines(report)
    assert f"FAIL  {model}: pose 'far': assembly: unreachable: loop 'leg1' cannot close: its end would be " \
        "0.570455 m from its first joint, beyond the chain's reach of 0.3 m (its link offsets and prismatic " \
        "joint(s) 'leg1_p' up to 0.3 m)" in lines
    assert f"wrote {expectation_path(model)} (pose 'far' did not compute: kept unchanged)" in lines
    assert "# Pose 'far' did not assemble or K was not computable: its table is kept from the previous file, " \
        "unchanged." in expectation_path(model).read_text()
    from pm2e_pin.cli import main
    capsys.readouterr()
    assert main(["check", str(model), "--update"]) == 1
    assert doc == tomllib.loads(expectation_path(model).read_text())  # a second update: the same file
