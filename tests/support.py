"""Helpers shared by test modules: running the CLI, small model texts, copies of bundled models."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from importlib.metadata import entry_points
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from conftest import MODELS, ROOT
from lxml import etree

from pm2e_pin.check.checks import expectation_path
from pm2e_pin.model.extension import NS

MECH_I_POSES = ["I-a", "I-b", "I-c", "I-d", "I-e", "I-f", "I-g", "I-h"]

PM2E = Path(sys.executable).parent / "pm2e"
COMMAND = [str(PM2E)] if PM2E.exists() else [sys.executable, "-m", "pm2e_pin"]


def run(*args, check=True):
    out = subprocess.run(COMMAND + [str(a) for a in args], capture_output=True, text=True)
    if check:
        assert out.returncode == 0, out.stderr
    return out


MINI = f"""<?xml version="1.0"?>
<robot name="mini" xmlns:pm2e="{NS}">
  <link name="base"/>
  <link name="ee"/>
  <link name="ee_a"/>
  <link name="l1"/>
  <link name="tip"/>
  <joint name="ee_free" type="floating"><parent link="base"/><child link="ee"/></joint>
  <joint name="ee_a_fixed" type="fixed"><parent link="ee"/><child link="ee_a"/><origin xyz="0.1 0 0"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-7" upper="7" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="tip"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="1" effort="1" velocity="1"/></joint>
  <pm2e:mechanism planar="true"/>
  <pm2e:end_effector name="ee" link="ee"/>
  <pm2e:loop name="leg" type="planar" link="tip" to="ee_a"/>
  <pm2e:joint name="j1" role="zero_stiffness"/>
  <pm2e:joint name="j2" role="passive_compliant" stiffness="100" rest="0.05"/>
</robot>
"""


def copy_model(tmp_path, name="mechanism_I", with_expectations=True, folder="."):
    d = tmp_path / folder
    d.mkdir(parents=True, exist_ok=True)
    model = d / f"{name}.urdf"
    shutil.copy(MODELS / f"{name}.urdf", model)
    if with_expectations:
        shutil.copy(MODELS / f"{name}.expect.toml", expectation_path(model))
    return model


def set_joint_stiffness(model, joint, factor):
    """Scale the stiffness of ``<pm2e:joint name=joint>`` in a model file; returns the new value."""
    doc = etree.parse(str(model))
    (el,) = doc.getroot().findall(f"{{{NS}}}joint[@name='{joint}']")
    k = float(el.get("stiffness")) * factor
    el.set("stiffness", repr(k))
    doc.write(str(model))
    return k


def plugin_args() -> list[str]:
    """``-p pm2e_pin.check.pytest_plugin`` unless the installed package registers it (it does once
    installed from this tree, as in CI; an older editable install may not)."""
    installed = any(ep.value == "pm2e_pin.check.pytest_plugin" for ep in entry_points(group="pytest11"))
    return [] if installed else ["-p", "pm2e_pin.check.pytest_plugin"]


def code_blocks(path, lang):
    return re.findall(rf"```{lang}\n(.*?)```", (ROOT / path).read_text(), re.S)


def as_nobody() -> list[str] | None:
    """A command prefix that runs as user nobody, if this machine can (CI runs as root, who may read and
    write anything): [] for a user who is not root, None where it cannot."""
    if os.geteuid() != 0:
        return []
    tool = shutil.which("setpriv")
    if tool is None:
        return None
    prefix = [tool, "--reuid=65534", "--regid=65534", "--clear-groups"]
    probe = subprocess.run(prefix + COMMAND + ["--version"], capture_output=True, text=True, check=False)
    return prefix if probe.returncode == 0 else None


needs_proc = pytest.mark.skipif(not os.path.exists("/proc/net/tcp"), reason="needs Linux /proc/net/tcp")


def with_inertials(model: Path, folder: Path, seed: int = 0) -> Path:
    """A copy of a bundled model with an <inertial> on every link but the base (masses of 20 to
    200 g, centres of mass a few centimetres off the link frames): the models carry none, and
    gravity needs them. Sidecars and MJCF files are copied as they are."""
    import random
    rnd = random.Random(seed)
    text = model.read_text()

    def inertial(m):
        name = m.group(1)
        if name in ("base", "world"):
            return m.group(0)
        mass = rnd.uniform(0.02, 0.2)
        c = " ".join(f"{rnd.uniform(-0.02, 0.02):.6f}" for _ in range(3))
        return (f'<link name="{name}"><inertial><origin xyz="{c}" rpy="0 0 0"/><mass value="{mass:.6f}"/>'
                '<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>')
    out = folder / model.name
    out.write_text(re.sub(r'<link name="([^"]+)"\s*/>', inertial, text))
    return out


def scaled_error(mech, cfg, A, B) -> float:
    """max |A - B| / max |B| of two labelled matrices with lengths scaled by the mechanism's size, so
    that N/m and N m/rad entries compare (the relative error of a stiffness matrix)."""
    from pm2e_pin.kinematics.assembly import mechanism_size
    from pm2e_pin.labelled import is_rotational
    length = mechanism_size(mech, cfg.q)
    S = np.diag([1.0 if is_rotational(a) else length for a in B.rows])
    a, b = np.asarray(A.values if hasattr(A, "values") else A), np.asarray(B.values)
    return float(np.abs(S @ (a - b) @ S).max() / np.abs(S @ b @ S).max())


def interrupt_on_progress(args, done: str, limit: float = 600.0, group: bool = False) -> tuple[int, str, str]:
    """Run ``pm2e ARGS`` with its stderr on a pseudo-terminal, so that it draws its progress bar; send
    SIGINT as soon as the bar matches the regex ``done`` (some work done, more to do), and return
    (exit status, stdout, stderr). ``group``: to every process of its process group (its own), as
    Ctrl-C in a terminal does. ``limit`` (s) only bounds a run that never shows that progress."""
    import fcntl
    import pty
    import select
    import signal
    import struct
    import tempfile
    import termios
    import time
    master, terminal = pty.openpty()
    fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # a bar needs a width
    with tempfile.TemporaryFile("w+") as stdout:
        # SIGINT as a terminal's foreground job has it, even where this run inherited it ignored (a job
        # started with & by a shell without job control): an ignored SIGINT stays ignored across exec
        proc = subprocess.Popen(COMMAND + [str(a) for a in args], stdout=stdout, stderr=terminal, text=True,
                                start_new_session=group,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
        os.close(terminal)
        seen, sent, deadline = b"", False, time.monotonic() + limit
        try:
            while select.select([master], [], [], max(0.0, deadline - time.monotonic()))[0]:
                try:
                    chunk = os.read(master, 65536)
                except OSError:  # EIO: the command has closed the terminal (it exited)
                    break
                if not chunk:
                    break
                seen += chunk
                if not sent and re.search(done, seen.decode(errors="replace")):
                    os.killpg(proc.pid, signal.SIGINT) if group else proc.send_signal(signal.SIGINT)
                    sent = True
        finally:
            os.close(master)
            if proc.poll() is None and not sent:
                proc.kill()
        status = proc.wait(timeout=limit)
        stdout.seek(0)
        out = stdout.read()
    err = seen.decode(errors="replace")
    assert sent, f"no progress matching {done!r} was shown: {err[-2000:]}"
    return status, out, err


# ----------------------------------------------------------------------------- the bad-input tables


def pm2e(capfd, *args) -> tuple[int, list[str], list[str]]:
    """Run ``pm2e ARGS`` in-process: (exit status, stdout lines, stderr lines)."""
    from pm2e_pin.cli import main
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    out, err = capfd.readouterr()
    return code, out.splitlines(), err.splitlines()


@dataclass(frozen=True)
class Case:
    """One row of a bad-input table: ``args(tmp_path)`` -> command line; the exit status and a
    regex for the one line (``pm2e: error: ...`` for status 2, the ``FAIL`` line of ``pm2e check``
    for status 1)."""

    kind: str
    id: str
    args: object
    status: int
    line: str


def assert_one_line(case: Case, tmp_path, capfd) -> None:
    """Run a bad-input case and check the contract: its status, one line matching ``case.line``,
    no traceback."""
    code, out, err = pm2e(capfd, *case.args(tmp_path))
    assert code == case.status, (code, out, err)
    if case.status == 2:
        assert len(err) == 1 and err[0].startswith("pm2e: error: "), err
        assert re.search(case.line, err[0]), err[0]
        assert not any("Traceback" in line for line in out)
    else:
        assert err == [], err
        fail = [line for line in out if line.startswith("FAIL")]
        assert len(fail) == 1 and re.search(case.line, fail[0]), fail


def validation_record(mech, pose, ee, disp, before, after, sensor=None, eps=None):
    """A displacement record of ``mech`` at ``pose`` (its twist from the displacement text) and its
    assembled configuration."""
    import pm2e_pin
    from pm2e_pin.studies import measurements as M
    from pm2e_pin.studies import simulation as S

    cfg = pm2e_pin.assemble(mech, pose)
    twist = S.displacement_twist(mech, cfg, S.parse_displacement(mech, disp))
    return M.Record(1, "r", pm2e_pin.named_pose(mech, pose), ee, eps or S.parse_resolutions(None),
                    displacement=twist, sensor=sensor, before=np.asarray(before, float),
                    after=np.asarray(after, float)), cfg


def markdown_rows(text: str, head: str) -> list[list[str]]:
    """The rows of the markdown table whose header line starts with ``head`` (cells stripped)."""
    lines = text.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith(head))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split(" | ")])
    return rows
