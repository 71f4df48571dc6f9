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

:func:`check_outputs` and :func:`check_report_folder` refuse, before a command computes anything,
an output that would overwrite an input or another output, or cannot be written; a report folder
(:func:`atomic_directory`) is built beside its place and renamed, and only ever replaces a new
folder or an earlier report of the same command (marked by :data:`REPORT_MARKER`).

This module depends on :mod:`pm2e_pin.errors` and the standard library only.
"""
from __future__ import annotations

import contextlib
import os
import shutil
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


# ----------------------------------------------------------------------------- outputs, checked before any work


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name one file: the same inode (a hard link too) or, where one does not
    exist yet, the same real path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


def _device(path: str) -> bool:
    """An existing path that is neither a regular file nor a folder (/dev/null, a pipe): written in place."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return False
    return not (stat.S_ISREG(mode) or stat.S_ISDIR(mode))


def folder_problem(shown: str) -> str | None:
    """Why no file can be written at ``shown``: its folder does not exist, or may not be written in."""
    folder = os.path.dirname(os.path.realpath(shown))
    named = os.path.dirname(shown) or "."
    if not os.path.isdir(folder):
        return f"the directory '{named}' does not exist"
    if not os.access(folder, os.W_OK | os.X_OK):
        return f"cannot write in the directory '{named}' (Permission denied)"
    return None


def check_outputs(outputs, inputs=()) -> None:
    """Refuse, before any work, output files that cannot be written or would be written over an
    input or over each other.

    ``outputs``: ``(option, path)`` pairs as the user gave them (a path of None: not given);
    ``inputs``: ``(what, path)`` pairs, e.g. ``("the model file", "m.urdf")``. Paths are compared
    as files (:func:`same_file`: links and hard links too); a device or a pipe (``/dev/null``,
    ``/dev/stdout`` on a terminal) is written in place and never compared.
    """
    given = [(option, os.fspath(path)) for option, path in outputs if path is not None]
    for k, (option, path) in enumerate(given):
        if os.path.isdir(path):
            raise Pm2eError(path, option, "is a directory, not a file")
        if _device(path):
            continue
        for what, source in inputs:
            if source is not None and same_file(path, source):
                raise Pm2eError(path, option, f"is {what}: an output is never written over a file the command "
                                "reads; give another path")
        for other, earlier in given[:k]:
            if not _device(earlier) and same_file(path, earlier):
                raise Pm2eError(path, f"{other} and {option}", "name the same file: give each output its own path")
        problem = folder_problem(path)
        if problem:
            raise Pm2eError(path, option, problem)


def already_written(exc: Pm2eError, written) -> Pm2eError:
    """The error of a write that failed, saying which files were written before it (``written``)."""
    if not written:
        return exc
    problem = exc.problem.replace("; nothing was written", "")
    return Pm2eError(exc.file, exc.element, f"{problem}; already written: {', '.join(map(str, written))}")


def write_each(writes) -> list[str]:
    """Run ``(path, write)`` pairs in turn (a path of None: not asked for); the paths written (those a
    write returns as a list, else its path). A write that fails says which files were written before it."""
    written = []
    for path, write in writes:
        if path is None:
            continue
        try:
            paths = write()
        except Pm2eError as exc:
            raise already_written(exc, written) from None
        written += paths if isinstance(paths, list) else [path]
    return written


# ----------------------------------------------------------------------------- report folders

#: the file that marks a folder as a report pm2e wrote, naming the command and its files
REPORT_MARKER = ".pm2e-report"
_MARKER_HEAD = "# pm2e report folder: "


def _holds(folder: str, path: str) -> bool:
    return path == folder or path.startswith(folder.rstrip(os.sep) + os.sep)


def check_report_folder(path: str | os.PathLike, command: str, option: str | None = None,
                        inputs=()) -> tuple[str, ...] | None:
    """Refuse a report folder ``command`` may not write: it is written new, or over an earlier report of
    ``command`` (marked by :data:`REPORT_MARKER`) that holds nothing but the files that report wrote.
    Returns the earlier report's files (None: there is none). ``inputs`` as for :func:`check_outputs`:
    the folder may not hold any of them."""
    shown = os.fspath(path)
    real = os.path.realpath(shown)
    if _holds(real, os.getcwd()):
        raise Pm2eError(shown, option, "is the current folder or holds it: give a new folder's name for the report")
    if os.path.lexists(shown) and not os.path.isdir(shown):
        raise Pm2eError(shown, option, "exists and is not a folder: give a new folder's name for the report")
    for what, source in inputs:
        if source is not None and _holds(real, os.path.realpath(source)):
            raise Pm2eError(shown, option, f"holds {what} ({source}): give a new folder's name for the report")
    missing = _existing_ancestor(shown.rstrip(os.sep))
    above = os.path.dirname(missing) or "."
    if os.path.lexists(above) and not os.path.isdir(above):
        raise Pm2eError(shown, option, f"'{above}' exists and is not a folder: give a new folder's name for the report")
    problem = folder_problem(missing)
    if problem:
        raise Pm2eError(shown, option, problem)
    if not os.path.isdir(real):
        return None
    return _earlier_report(shown, real, command, option)


def _existing_ancestor(shown: str) -> str:
    """``shown`` if its folder exists, else the first of its missing folders (the report makes them,
    new, as ``mkdir -p`` does; what is checked is that their existing parent may be written in)."""
    missing = shown
    while os.path.dirname(missing) and not os.path.lexists(os.path.dirname(missing)):
        missing = os.path.dirname(missing)
    return missing


def _make_parents(real: str) -> list[str]:
    """Make the missing folders above ``real`` (new ones, returned from the deepest, to remove on failure)."""
    made, folder = [], os.path.dirname(real)
    while not os.path.isdir(folder):
        made.append(folder)
        folder = os.path.dirname(folder)
    for f in reversed(made):
        os.mkdir(f)
    return made


def _earlier_report(shown: str, real: str, command: str, option: str | None) -> tuple[str, ...]:
    """The files an earlier report of ``command`` in folder ``real`` wrote; an error if it is not one."""
    try:
        with open(os.path.join(real, REPORT_MARKER), encoding="utf-8") as f:
            lines = f.read(1 << 16).splitlines()
    except (OSError, UnicodeDecodeError):
        lines = []
    if not lines or not lines[0].startswith(_MARKER_HEAD):
        raise Pm2eError(shown, option, f"is a folder that {command} did not write (it holds no {REPORT_MARKER}); "
                        "pm2e replaces only its own reports: give a new folder's name for the report")
    writer = lines[0][len(_MARKER_HEAD):].strip()
    if writer != command:
        raise Pm2eError(shown, option, f"is a report folder of {writer}, not of {command}: give a new folder's "
                        "name for the report")
    own = {n for n in lines[1:] if n and not n.startswith("#") and os.path.basename(n) == n and n not in (".", "..")}
    own.add(REPORT_MARKER)
    entries = sorted(os.listdir(real))
    foreign = [n for n in entries if n not in own or os.path.isdir(os.path.join(real, n))]
    if foreign:
        more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
        raise Pm2eError(os.path.join(shown, foreign[0]), option, f"is not a file of the report {command} wrote "
                        f"in this folder{more}: move it away, or give a new folder's name for the report")
    return tuple(entries)


class FolderWriter:
    """The files of a folder being built by :func:`atomic_directory`: ``write(NAME, DATA)``."""

    def __init__(self, tmp: str, shown: str, unchanged: str):
        self._tmp, self._shown, self._unchanged = tmp, shown, unchanged
        self.names: list[str] = []

    def write(self, name: str, data: str | bytes) -> None:
        blob = data.encode("utf-8") if isinstance(data, str) else data
        try:
            with open(os.path.join(self._tmp, name), "wb") as f:
                f.write(blob)
        except OSError as exc:
            raise Pm2eError(os.path.join(self._shown, name), None,
                            f"cannot write it ({os_problem(exc)}); {self._unchanged}") from None
        self.names.append(name)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike, command: str):
    """``with atomic_directory(DIR, "pm2e validate") as folder: folder.write(NAME, DATA)``: the report
    folder DIR, whole or not at all.

    The files go into a temporary folder beside DIR, with :data:`REPORT_MARKER` naming ``command``
    and them; on success it is renamed to DIR, which may be new or an earlier report of ``command``
    holding only its own files (:func:`check_report_folder`; anything else is an error that changes
    nothing). On any error, DIR is as it was and the temporary folder is removed. The folder's
    permissions are those the umask allows (an earlier report's, when it is replaced).
    """
    shown = os.fspath(path)
    old = check_report_folder(shown, command)
    real = os.path.realpath(shown)
    unchanged = "the previous report is unchanged" if old is not None else "nothing was written"
    mode = stat.S_IMODE(os.stat(real).st_mode) if old is not None else 0o777 & ~_umask()
    made = []
    try:
        made = _make_parents(real)
        tmp = tempfile.mkdtemp(dir=os.path.dirname(real), prefix=f".{os.path.basename(real)}.", suffix=".pm2e-tmp")
    except OSError as exc:
        _remove_new(made)
        raise Pm2eError(shown, None, f"cannot write the report folder ({os_problem(exc)}); {unchanged}") from None
    try:
        folder = FolderWriter(tmp, shown, unchanged)
        yield folder
        folder.write(REPORT_MARKER, f"{_MARKER_HEAD}{command}\n# {command} replaces this folder whole when it "
                     "writes the report again, and refuses to if it holds any file but these:\n"
                     + "".join(f"{n}\n" for n in sorted(folder.names)))
        os.chmod(tmp, mode)
        _replace_folder(real, tmp, old)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_new(made)
        raise Pm2eError(shown, None, f"cannot write the report folder ({os_problem(exc)}); {unchanged}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        _remove_new(made)
        raise
    _sync_directory(os.path.dirname(real))


def _remove_new(made: list[str]) -> None:
    """Remove the (still empty) folders a failed report made, the deepest first."""
    for f in made:
        with contextlib.suppress(OSError):
            os.rmdir(f)


def _replace_folder(real: str, tmp: str, old: tuple[str, ...] | None) -> None:
    """Rename ``tmp`` to ``real``; an earlier report there is moved aside first, and removed (its
    own files only) once the new one is in place, or put back if that fails."""
    if old is None:
        os.rename(tmp, real)
        return
    aside = tempfile.mkdtemp(dir=os.path.dirname(real), prefix=f".{os.path.basename(real)}.", suffix=".pm2e-old")
    os.rmdir(aside)
    os.rename(real, aside)
    try:
        os.rename(tmp, real)
    except BaseException:  # an error or an interrupt: the earlier report back in its place
        os.rename(aside, real)
        raise
    for name in old:
        with contextlib.suppress(OSError):
            os.unlink(os.path.join(aside, name))
    with contextlib.suppress(OSError):
        os.rmdir(aside)  # not removed if something new appeared in it meanwhile: nothing is lost
