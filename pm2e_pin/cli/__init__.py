"""``pm2e``: the command line, one module per command.

    pm2e info MODEL
    pm2e stiffness MODEL --pose NAME [--loading thesis|exact|none] [--moment-arm ee|base] [--json]
    pm2e stiffness MODEL --ee x=0.18,y=0.147,rz=0
    pm2e wrench MODEL --pose NAME [--relative-to POSE] [--frame ee|measurement|world] [--json]
    pm2e deflect MODEL --pose NAME --load fx=..,fy=.. [--gravity gx,gy,gz] [--steps N] [--json]
    pm2e view MODEL --pose NAME [--wrench fx=..,fy=..,mz=.. | --ee1-wrench .. --ee2-wrench ..] [--scale S]
              [--chain CHAIN] [--html OUT.html]
    pm2e check MODEL... [--expect FILE] [--update] [--junit-xml OUT.xml] [--json]
    pm2e export MODEL -o FILE          the pm2e URDF form of an MJCF, Gepetto, xacro or sidecar model
    pm2e reproduce [--json|--markdown] [--models DIR] [-o FILE]
    pm2e validate MODEL DATA [--models none,thesis,exact,differential] [--report DIR] [--static] [--power]
    pm2e simulate-measurements MODEL [--poses ...] [--displacements ...] --truth VARIANT -o DATA [--noise ...]
              [--seed ...]
    pm2e map MODEL --grid x=..:..:N,y=.. --metric kmin-trans,cond [--csv F] [--plot F.png] [--out F.npz]
    pm2e sweep MODEL --vary NAME=START:STOP:N --over GRID --metric ... [--csv F] [--plot F.png]
    pm2e design MODEL --vary NAME=LO:HI --over GRID --objective 'max worst kmin-trans' [--constraint ...]
              [--out BEST_MODEL] [--report DIR] [--plot F.png]
    pm2e sensitivity MODEL --pose NAME --params NAME,... [--metric M] [--tolerance NAME=+-VALUE]

Each command module has ``add_parser(sub)`` and ``run(args)``: it parses its options, calls the
stage that computes the answer, and prints it. Bad input prints one line
``pm2e: error: FILE: ELEMENT: PROBLEM`` and exits with status 2. Only the module of the command
given is imported (``pm2e stiffness`` does not import matplotlib, Dask or the viewer).
"""
from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import Pm2eError, printable
from ..threads import one_thread_per_process

#: the commands, by the name of their module in this package (imported when used)
COMMANDS = ("info", "stiffness", "wrench", "deflect", "view", "check", "export", "reproduce", "validate",
            "simulate_measurements", "map", "sweep", "design", "sensitivity")


def command_module(name: str):
    return importlib.import_module(f"{__name__}.{name}")


def __getattr__(name: str):
    if name == "parse_joint_stiffness":  # part of the CLI's Python API
        from .common import parse_joint_stiffness
        return parse_joint_stiffness
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Parser(argparse.ArgumentParser):
    """argparse with its usage errors as one line, ``pm2e: error: ...``, like every other error."""

    def error(self, message: str):
        self.exit(2, f"pm2e: error: {_one_line(message)} (see '{self.prog} --help')\n")


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``pm2e`` parser; given the command line, only its command's module is imported and
    added (all of them for ``pm2e --help`` or a command line without a known command)."""
    ap = _Parser(prog="pm2e", description="Cartesian stiffness of parallel manipulators "
                 "(Hoevenaars 2016) with Pinocchio.")
    ap.add_argument("--version", action="version", version=f"pm2e-pin {__version__}")
    sub = ap.add_subparsers(dest="command", required=True)
    first = next((a for a in (argv or []) if not a.startswith("-")), None)
    first = first.replace("-", "_") if first else first  # pm2e simulate-measurements: module simulate_measurements
    for name in ([first] if first in COMMANDS else COMMANDS):
        command_module(name).add_parser(sub)
    return ap


#: positional arguments, by their names in argparse's namespace, as the usage line names them; by
#: (command, name) where another command has an option of that name (``pm2e validate --models``)
POSITIONAL = {"model": "MODEL", ("check", "models"): "MODEL"}


def check_not_empty(args: argparse.Namespace) -> None:
    """An option given as an empty string (``--ee ""``, ``--pose ""``) is an error, never the
    same as leaving it out."""
    for key, value in vars(args).items():
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and not v.strip() for v in values):
            name = POSITIONAL.get((args.command, key)) or POSITIONAL.get(key) or "--" + key.replace("_", "-")
            raise Pm2eError(None, name, "is empty: give a value, or leave the option out")


def writable_or_creatable(folder: Path) -> bool:
    """Whether ``folder`` is a writable directory, or can be made one (``mkdir -p``)."""
    while not os.path.lexists(folder) and folder != folder.parent:  # os.path: False, not an error, if denied
        folder = folder.parent
    return os.path.isdir(folder) and os.access(folder, os.W_OK | os.X_OK)


def matplotlib_folders() -> list[Path]:
    """Where matplotlib will write its configuration and font cache: ``MPLCONFIGDIR``, else (Linux)
    ``$XDG_CONFIG_HOME/matplotlib`` and ``$XDG_CACHE_HOME/matplotlib`` (``~/.config``, ``~/.cache``),
    else ``~/.matplotlib``."""
    if os.environ.get("MPLCONFIGDIR"):
        return [Path(os.environ["MPLCONFIGDIR"])]
    try:
        home = Path.home()
    except RuntimeError:  # no HOME, no password entry
        return []
    if sys.platform.startswith(("linux", "freebsd")):
        return [Path(os.environ.get(var) or home / sub) / "matplotlib"
                for var, sub in (("XDG_CONFIG_HOME", ".config"), ("XDG_CACHE_HOME", ".cache"))]
    return [home / ".matplotlib"]


def quiet_matplotlib_folders() -> None:
    """Where matplotlib's folders cannot be written (HOME not writable, MPLCONFIGDIR read-only),
    matplotlib warns on stderr ("mkdir -p failed for path ~/.config/matplotlib") and makes a
    temporary one it leaves behind: give it one (``MPLCONFIGDIR``), removed when pm2e exits. Set
    before any command imports matplotlib; it costs a few stat calls and imports nothing."""
    folders = matplotlib_folders()
    if folders and all(writable_or_creatable(f) for f in folders):
        return
    import atexit
    import shutil
    import tempfile
    try:
        folder = tempfile.mkdtemp(prefix="pm2e-matplotlib-")
    except OSError:  # no writable temporary folder either: matplotlib says so itself
        return
    atexit.register(shutil.rmtree, folder, True)
    os.environ["MPLCONFIGDIR"] = folder


def main(argv: list[str] | None = None) -> int:
    args = build_parser(sys.argv[1:] if argv is None else argv).parse_args(argv)
    quiet_matplotlib_folders()
    one_thread_per_process()
    try:
        check_not_empty(args)
        with np.errstate(over="ignore", invalid="ignore"):  # what overflows is refused by name (finite)
            code = args.func(args)
        sys.stdout.flush()  # a full disk or a file-size limit on stdout: reported here, by name
        return code
    except Pm2eError as exc:
        print(f"pm2e: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or device the command reads or writes, outside the checked paths
        if isinstance(exc, BrokenPipeError):  # e.g. `pm2e ... | head`: the reader went away
            _silence_stdout()
            return 1
        if exc.filename is None and exc.errno in (errno.EFBIG, errno.ENOSPC, getattr(errno, "EDQUOT", None)):
            _silence_stdout()  # every file pm2e writes is named by its own error: this is the standard output
            exc.filename = "standard output"
        where = f"{printable(os.fsdecode(exc.filename))}: " if exc.filename else ""
        print(f"pm2e: error: {where}{_one_line(printable(str(exc.strerror or exc), keep_spaces=True))}",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        return 130


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that Python's final flush is quiet."""
    try:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    except (OSError, ValueError):  # pragma: no cover
        pass


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
