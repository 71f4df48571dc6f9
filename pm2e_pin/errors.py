"""Errors that name the file, the element and the problem.

Every error the package raises on bad input is a :class:`Pm2eError`; the CLI prints
its one-line message and exits with a non-zero status instead of a traceback.
"""
from __future__ import annotations


class Pm2eError(Exception):
    """Base class: ``str(err)`` is one line, ``file: element: problem``."""

    def __init__(self, file: str | None, element: str | None, problem: str):
        self.file = file
        self.element = element
        self.problem = problem
        parts = [p for p in (file, element, problem) if p]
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
