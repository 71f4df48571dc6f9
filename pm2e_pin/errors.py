"""Errors that name the file, the element and the problem.

Every error the package raises on bad input is a :class:`Pm2eError`; the CLI prints
its one-line message and exits with a non-zero status instead of a traceback. The message is
safe to print on any terminal: a file name's control characters (a raw ESC) and bytes that
are not UTF-8 are written as escapes (:func:`printable`).
"""
from __future__ import annotations


def printable(text: str, keep_spaces: bool = False) -> str:
    """``text`` with what a terminal would not show as itself written as Python's ``repr`` does:
    control characters as ``\\x1b``, ``\\n``, a byte that is not UTF-8 (a file name decoded
    with ``surrogateescape``) as ``\\xff``. ``keep_spaces``: white space stays as it is (a
    message is made one line by collapsing it)."""
    out = []
    for c in text:
        if c.isprintable() or (keep_spaces and c.isspace()):
            out.append(c)
        elif "\udc80" <= c <= "\udcff":  # an undecodable byte of a file name
            out.append(f"\\x{ord(c) - 0xdc00:02x}")
        else:
            out.append(repr(c)[1:-1])
    return "".join(out)


class Pm2eError(Exception):
    """Base class: ``str(err)`` is one line, ``file: element: problem``, printable
    (:func:`printable`: the file name escaped, control characters of the rest too)."""

    def __init__(self, file: str | None, element: str | None, problem: str):
        self.file = file
        self.element = element
        self.problem = problem
        parts = [printable(str(file))] if file else []
        parts += [printable(str(p), keep_spaces=True) for p in (element, problem) if p]
        super().__init__(": ".join(parts))


class ModelError(Pm2eError):
    """The model file is malformed or inconsistent (XML, URDF tree or pm2e extension)."""


class PoseError(Pm2eError):
    """A pose is unknown, malformed or cannot be reached (the loops do not close)."""


class SingularityError(Pm2eError):
    """A chain's twists are linearly dependent at the analysed configuration."""


class LoadError(Pm2eError):
    """A load is malformed: unknown component or joint, a value that is not finite, no inertials."""


class StiffnessError(Pm2eError):
    """A stiffness is missing or cannot be computed (e.g. a singular stiffness matrix)."""
