"""Reading and writing the user's files safely, and keeping C libraries' console noise out of the output.

:func:`write_atomic` never leaves a file half-written: the new contents go to a temporary
file in the same directory, which is flushed, synced and renamed over the old one, so that a
reader (or a crash, a kill, a full disk, a file-size limit) sees either the old file, byte for
byte, or the complete new one. Any failure raises :class:`~pm2e_pin.errors.Pm2eError` with one
line naming the file, what went wrong and that the old file is unchanged.

:func:`quiet_stderr` silences file descriptor 2 around a call into a C++ library that
prints its own diagnostics (urdfdom's ``Error: ...`` lines), and hands back what it printed.

:func:`read_bytes` reads a user's file, and says in one line why it cannot; :func:`read_text`
the same for a text file, which must be UTF-8.

This module depends on :mod:`pm2e_pin.errors` and the standard library only.
"""
from __future__ import annotations

import contextlib
import os
import stat
import sys
import tempfile
import threading

from .errors import Pm2eError

_STDERR_LOCK = threading.Lock()


def os_problem(exc: OSError) -> str:
    """An OSError as a short phrase: ``Permission denied``, ``No such file or directory``."""
    return exc.strerror or type(exc).__name__


def read_bytes(path: str | os.PathLike, what: str, error=Pm2eError, limit: int | None = None,
               missing: str = "file not found") -> bytes:
    """The bytes of a user's file (at most ``limit``); a file that cannot be read raises
    ``error`` (a :class:`~pm2e_pin.errors.Pm2eError` class) with one line naming it:
    ``missing``, ``is a directory, not a WHAT``, ``cannot read it (Permission denied)``."""
    shown = os.fspath(path)
    try:
        with open(shown, "rb") as f:
            data = f.read() if limit is None else f.read(limit + 1)
    except FileNotFoundError:
        raise error(shown, None, missing) from None
    except IsADirectoryError:
        raise error(shown, None, f"is a directory, not a{'n' if what[0] in 'aeiou' else ''} {what}") from None
    except OSError as exc:
        raise error(shown, None, f"cannot read it ({os_problem(exc)})") from None
    if limit is not None and len(data) > limit:
        raise error(shown, None, f"larger than {limit >> 20} MiB: not a {what}")
    return data


def read_text(path: str | os.PathLike, what: str, error=Pm2eError, limit: int | None = None,
              missing: str = "file not found", hint: str = "") -> str:
    """The UTF-8 text of a user's file (:func:`read_bytes`); text that is not UTF-8 raises ``error``
    naming the line and the byte, then ``hint`` (why it must be UTF-8)."""
    data = read_bytes(path, what, error, limit, missing)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise error(os.fspath(path), f"line {line}", f"not UTF-8 text (byte 0x{data[exc.start]:02x}){hint}") from None


def write_atomic(path: str | os.PathLike, data: str | bytes, what: str = "file") -> None:
    """Write ``data`` (text is UTF-8) to ``path`` atomically (see the module docstring).

    A symbolic link is followed (the file it names is replaced, the link kept); a path that
    is not a regular file (``/dev/stdout``, a pipe) is written directly, since it cannot be
    replaced; a directory is an error. The new file keeps the old one's permission bits (a
    new file gets those the umask allows).
    """
    shown = os.fspath(path)
    blob = data.encode("utf-8") if isinstance(data, str) else data
    target = os.path.realpath(shown)
    try:
        st = os.stat(shown)  # follows links, also those realpath cannot name (/dev/fd/63 of a pipe)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise Pm2eError(shown, None, f"cannot write the {what} ({os_problem(exc)})") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise Pm2eError(shown, None, f"cannot write the {what}: it is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        _write_in_place(shown, shown, blob, what)
        return
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        raise Pm2eError(shown, None, f"cannot write the {what}: the directory '{os.path.dirname(shown) or '.'}' "
                        "does not exist")
    unchanged = "; the old file is unchanged" if st is not None else "; nothing was written"
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{os.path.basename(target)}.", suffix=".pm2e-tmp")
    except OSError as exc:
        raise Pm2eError(shown, None, f"cannot write the {what} ({os_problem(exc)}){unchanged}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, stat.S_IMODE(st.st_mode) if st is not None else 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise Pm2eError(shown, None, f"cannot write the {what} ({os_problem(exc)}){unchanged}") from None
    _sync_directory(folder)


def _write_in_place(shown: str, target: str, blob: bytes, what: str) -> None:
    try:
        with open(target, "wb") as f:
            f.write(blob)
            f.flush()
    except OSError as exc:
        raise Pm2eError(shown, None, f"cannot write the {what} ({os_problem(exc)})") from None


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _sync_directory(folder: str) -> None:
    """Make the rename durable (POSIX); a file system that cannot sync a directory is skipped."""
    if not hasattr(os, "O_DIRECTORY"):  # pragma: no cover - Windows
        return
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:  # pragma: no cover
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - e.g. some network file systems
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def quiet_stderr():
    """Redirect file descriptor 2 to a temporary file for the duration; yields a list that
    receives the captured text (one string) when the block ends.

    For C and C++ code that prints to stderr itself (urdfdom): Python's ``sys.stderr`` is
    flushed first and keeps working. Calls are serialised, so that threads do not restore
    each other's descriptors.
    """
    captured: list[str] = []
    with _STDERR_LOCK:
        try:
            sys.stderr.flush()
        except (AttributeError, ValueError, OSError):  # pragma: no cover - no usable stderr
            pass
        try:
            saved = os.dup(2)
        except OSError:  # pragma: no cover - no descriptor 2 at all
            yield captured
            return
        with tempfile.TemporaryFile() as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield captured
            finally:
                os.dup2(saved, 2)
                os.close(saved)
                sink.seek(0)
                captured.append(sink.read().decode("utf-8", "replace"))


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike):
    """``with atomic_directory(DIR) as tmp:`` write everything into ``tmp``; on success ``tmp``
    replaces ``DIR`` (an existing ``DIR`` is kept until the new one is complete), on an error
    ``DIR`` is left as it was and ``tmp`` removed."""
    import shutil
    from pathlib import Path
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.", suffix=".pm2e-tmp"))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    old = None
    if path.exists():
        old = Path(tempfile.mkdtemp(dir=parent, prefix=f".{path.name}.", suffix=".old"))
        old.rmdir()
        os.replace(path, old)
    os.replace(tmp, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
